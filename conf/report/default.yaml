# Reports: tables and figures under <dir>; index.md ties them together. The default is the run's
# own folder (Hydra's run directory, or the job's folder of a sweep). A folder inside the
# project's committed reports/ is refused: `tumbench-publish <run folder>` copies a finished run there.
dir: ${hydra:runtime.output_dir}
figures: true
dpi: 120
