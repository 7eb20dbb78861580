// `palsim experiment`: the LF-VIO paper's experiments on synthetic data, one command each.
//
//   palsim experiment fov-sweep [--config exp.yaml] --out DIR   the band ablation (Table III)
//   palsim experiment table2    [--config exp.yaml] --out DIR   ten sequences, two bands (Table II)
//       [--resume] [--jobs N] [--jobs-file FILE] [--collect] [--external NAME=DIR[@camera]]...
//   palsim experiment run DIR RUN_ID                            one run (what the jobs file lists)
//
// An experiment is profiles x seeds sequences (rendered once each, the band being the VIO front
// end's mask only) times bands runs. Folder DIR:
//   experiment.yaml                 the resolved configuration (program version included); a resumed
//                                   or collected experiment must resolve to the same text
//   vio.yaml                        the VIO options every run uses
//   sequences/<profile>_s<seed>/    the generated sequences (or the config's sequences_dir)
//   runs/<profile>_s<seed>/<band>/  per run: est.tum, frames.csv, init.csv, vio.yaml (palsim vio's
//                                   run folder), vio.log, eval.json (palsim eval-vio's report.json)
//                                   and run.yaml (what ran: ids, seed, band, command, version,
//                                   written last: a run is finished when it is there)
//   runs.csv                        one row per run
//   table.csv, table.md             fov-sweep: per band over the runs; table2: per sequence and band
//   plots/, report.html             pictures (matplotlib, tools/plots/palsim_plots.py) and one page
//                                   linking every table and picture
// A run works in runs/<seq>/<band>.tmp-<pid> and is renamed into place when complete, so a killed
// experiment leaves nothing that looks finished; --resume skips the finished runs (and clears the
// temporaries of dead processes). --jobs-file writes one `palsim experiment run DIR RUN_ID` line per
// unfinished run (for GNU parallel or a Slurm array, tools/cluster/) and --collect builds the tables
// from the finished run folders: the same bytes as a run in one process.
#pragma once

#include <CLI/CLI.hpp>

namespace palsim::cli {

void addExperimentCommand(CLI::App& app);

}  // namespace palsim::cli
