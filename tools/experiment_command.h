// `palsim experiment`: the LF-VIO paper's experiments on synthetic data, one command each.
//
//   palsim experiment fov-sweep [--config exp.yaml] --out DIR   the band ablation (Table III)
//   palsim experiment table2    [--config exp.yaml] --out DIR   ten sequences, two bands (Table II)
//       [--resume] [--jobs N] [--bands-per-job N] [--jobs-file FILE] [--collect] [--external NAME=DIR[@camera]]...
//   palsim experiment run DIR RUN_ID... [--threads N]            runs of one sequence (a jobs file's line)
//
// An experiment is profiles x seeds sequences (rendered once each, the band being the VIO front
// end's mask only) times bands runs. A job is the unfinished runs of one sequence (--bands-per-job
// at a time, 0 = all) in one process: one `palsim vio` with a --band per run decodes each image
// once for all of them, and each band's result is the one of a run by itself, bit for bit. Folder DIR:
//   experiment.yaml                 the resolved configuration (program version included); a resumed
//                                   or collected experiment must resolve to the same text
//   vio.yaml                        the VIO options every run uses (default: config/vio/experiment.yaml
//                                   over the VIO's defaults)
//   sequences/<profile>_s<seed>/    the generated sequences (or the config's sequences_dir)
//   runs/<profile>_s<seed>/<band>/  per run: est.tum, frames.csv, init.csv, vio.yaml (palsim vio's
//                                   run folder), vio.log (of the job's palsim vio, all its bands),
//                                   eval.json (palsim eval-vio's report.json) and run.yaml (what
//                                   ran: ids, seed, band, command, version, the job's wall time and
//                                   run count; written last: a run is finished when it is there)
//   runs.csv                        one row per run
//   table.csv, table.md             fov-sweep: per band over the runs; table2: per sequence and band
//   plots/, report.html             pictures (matplotlib, tools/plots/palsim_plots.py) and one page
//                                   linking every table and picture
// A run works in runs/<seq>/<band>.tmp-<pid> and is renamed into place when complete, so a killed
// experiment leaves nothing that looks finished; --resume skips the finished runs (and clears the
// temporaries of dead processes). --jobs-file writes one `palsim experiment run DIR RUN_ID...` line
// per job (for GNU parallel or a Slurm array, tools/cluster/) and --collect builds the tables from
// the finished run folders: the same bytes as a run in one process.
#pragma once

#include <CLI/CLI.hpp>

namespace palsim::cli {

void addExperimentCommand(CLI::App& app);

}  // namespace palsim::cli
