#!/usr/bin/env bash
# make mutation, Python side: mutmut (requirements.txt pins it) on tools/assg_tools, killed by the
# Python tests of `make check` (tests/python, not marked slow). It runs in a scratch copy of the
# tree (the working tree is never written; the copy is removed at the end, Ctrl-C included), with
# the built programs of build/ (run `make check` first) so that the tests that run them pass.
#
#   scripts/mutation_py.sh [MUTANT_NAME_PATTERN...]   e.g. 'assg_tools.report*'; default: all
#   MUTATION_PY_ONLY='tools/assg_tools/schema.py tools/assg_tools/can/*' scripts/mutation_py.sh
#       mutates only these files (mutmut's only_mutate globs; a pattern of mutant names still
#       makes mutmut generate the mutants of every file first, which takes long)
#
# Left out: test_every_committed_ini_file_follows_the_readers_rules (it lists the committed files
# with git ls-files, and mutmut's copy mutants/ is no git work tree; it checks the INI files, not
# tools/assg_tools), and test_package_dbc_is_the_firmware_dbc (that the package's DBC is a symlink to
# the firmware's: mutmut copies it as a file), and the guide's shell examples (test_docs: they run the
# console scripts in a directory of their own, where a mutated assg_tools finds no mutmut
# configuration; setup.cfg goes into mutants/ for those that run in the tree), and test_mutate_c.py (it
# tests scripts/mutate_c.py with git, and mutants/ is no git work tree). mutmut prints its summary; `mutmut results` lists the survivors, written to
# build/mutation/mutmut-results.txt (make mutation puts the counts in results/mutation.md).
# In setup.cfg mutmut takes one pytest argument per line; no deprecated key (its warnings go to the
# stderr of the console scripts, which tests check).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
OUT=$ROOT/build/mutation
mkdir -p "$OUT"
SCRATCH=$(mktemp -d /tmp/assg-mutmut-XXXXXX)
trap 'rm -rf "$SCRATCH"' EXIT
trap 'exit 130' INT TERM   # so that the EXIT trap removes the copy on Ctrl-C and kill too

# the sources, tracked and untracked but not ignored, and build/ with its time stamps
git ls-files -z -co --exclude-standard | xargs -0 cp --parents -a -t "$SCRATCH" 2>/dev/null || true
cp -a build "$SCRATCH/" 2>/dev/null || true
rm -rf "$SCRATCH/build/mutation"
cd "$SCRATCH"
# mutmut names a module by its path, leaving out only a leading src/: the package moves to src/
# (tools/ a link to it), so that the mutants' names are assg_tools.*, the names the tests import
mv tools src && ln -s src tools
# everything but the package under mutation goes next to it in mutants/ (mutmut's also_copy):
# the tests find the root as tests/python/../.. and run the programs of build/
also=$(ls -A | grep -v -x -e src -e build-mutmut | sed 's/.*/    &/')
cat > setup.cfg <<EOF
[mutmut]
source_paths = src/
only_mutate = src/assg_tools/*
pytest_add_cli_args_test_selection = tests/python/
pytest_add_cli_args =
    -m
    not slow
    -p
    no:cacheprovider
    -q
    --deselect
    tests/python/test_tools_outputs_true.py::test_every_committed_ini_file_follows_the_readers_rules
    --deselect
    tests/python/test_can_doc.py::test_package_dbc_is_the_firmware_dbc
    --deselect
    tests/python/test_docs.py::test_the_guides_shell_examples_print_what_it_shows
    --ignore
    tests/python/test_mutate_c.py
also_copy =
$also
    src/pyproject.toml
    setup.cfg
EOF
if [ -n "${MUTATION_PY_ONLY:-}" ]; then
    set -f  # the globs are mutmut's, not the shell's
    sed -i '/^only_mutate = /d' setup.cfg
    { echo "only_mutate ="; for g in $MUTATION_PY_ONLY; do echo "    src/${g#tools/}"; done; } >> setup.cfg
    set +f
fi
export PYTHONPATH=$SCRATCH/mutants/src
# the directory must exist when Python starts: a sys.path entry that does not exist yet is cached as
# having no finder, and assg_tools then comes from the venv's editable install (the unmutated
# working tree): every mutant would survive
mkdir -p "$SCRATCH/mutants/src"
export EHA_OPENLOOP=$SCRATCH/mutants/build/gcc-float/eha_openloop
nice -n 10 "$ROOT/.venv/bin/mutmut" run --max-children 1 "$@" 2>&1 | tee "$OUT/mutmut-run.log" | tail -n 40
"$ROOT/.venv/bin/mutmut" results --all true > "$OUT/mutmut-results.txt" 2>&1 || \
    "$ROOT/.venv/bin/mutmut" results > "$OUT/mutmut-results.txt" 2>&1 || true
echo "mutation_py: results in $OUT/mutmut-results.txt"
