/*
 * The runner's replay mode (host only): the C plant driven by a logged motor speed command, for the offline
 * identification (tools/assg_tools/ident.py, docs/identification.md).  No controller runs: the plant is open
 * loop, and the plant's outputs are written at the log's sample times.
 *
 *   assg_sil --replay LOG.csv [--plant FILE] [--set plant.section.key=value ...] [--y0 M]
 *            [--outputs COLS] [--out FILE] [--batch]
 *
 * LOG.csv: a header line naming the columns, then one row per sample, comma-separated decimal numbers.
 * Columns: t_s (strictly increasing, steps in (0, 1] s) and u_rpm (the motor speed command) are required;
 * load_n (the external load force, + opposes extension; default 0) and pos_m (its first row is the initial
 * position when --y0 is not given) are read when present; other columns are ignored, so a CSV of the runner
 * itself (--csv) replays as it is.  Row k's command is held from t_k to t_(k+1) (zero-order hold, as the
 * control loop applies it) with row k's load; row k's outputs are the plant's state at t_k, before the step.
 * The plant starts at rest at the initial position with the pressures that hold row 0's load
 * (eha_plant_equilibrium(); for a zero load exactly the state eha_plant_init() gives).
 *
 * Output (--out FILE, default stdout): a CSV with the header t_s,<COLS> and one row per log row; COLS (comma-
 * separated, default all) from pos_m, vel_m_s, p_h_bar, p_r_bar (absolute), omega_rpm (the motor speed).
 *
 * --batch: many parameter sets in one process (the fitter's mode).  Each line of stdin is one set: blank-
 * separated plant.section.key=value overrides on the plant of --plant and --set (an empty line: that plant).
 * For each line one block on stdout: "ok N" and N rows of the COLS values (blank-separated, without t_s), or
 * one line "error MESSAGE" (the set is refused or the plant failed at a time it names); the next line is
 * read after the block is flushed.  End of input ends the run with status 0.
 *
 * Exit status: 0 done; 1 an input file or the plant refused (one line on stderr naming the file, line and
 * column or the key); 2 usage.
 */
#ifndef SIL_REPLAY_H
#define SIL_REPLAY_H

/* At most this many log rows (1000 s at the 1 ms control period). */
#define SIL_REPLAY_MAX_ROWS 1000000L

/* 1 if the command line asks for the replay mode (an argument is --replay), else 0. */
int sil_replay_wanted(int argc, char *const *argv);

/* The replay mode's main(): the exit status. */
int sil_replay_main(int argc, char **argv);

#endif /* SIL_REPLAY_H */
