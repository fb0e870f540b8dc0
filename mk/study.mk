# The controller study (docs/sil.md, "The study"): every controller tuned on every
# condition of scenarios/study/ with 5 seeds, evaluated on the condition's sine and
# trapezoid in both builds.  Runs on Dask distributed: a LocalCluster of STUDY_WORKERS
# worker processes, or an existing scheduler (make study SCHEDULER=tcp://HOST:8786).
# STUDY_SMALL=1: the small configuration (2 conditions, 2 controllers, 2 seeds, tiny
# budgets, 3 s scenarios) into build/study-small/ instead of results/.
# Resumable: each tuning cell (condition x controller x seed) is stored in STUDY_CACHE as soon
# as it ends, keyed by the hash of its inputs; a re-run takes the cells whose key is there.
STUDY_WORKERS ?= 2
SCHEDULER ?=
STUDY_SMALL ?=
STUDY_OUT := $(if $(STUDY_SMALL),$(BUILD)/study-small,results)
STUDY_CACHE ?= $(BUILD)/study-cache
STUDY_ARGS := --bin $(SIL_BIN) --out $(STUDY_OUT) --workers $(STUDY_WORKERS) --cache $(STUDY_CACHE) \
	$(if $(SCHEDULER),--scheduler $(SCHEDULER)) $(if $(STUDY_SMALL),--small)

.PHONY: study
study: deps sil-bin ## the controller study (tuned on every condition, 5 seeds, gated) on Dask: results/study.*
	$(Q)$(TOOLS_PY) -m assg_tools.study $(STUDY_ARGS)
