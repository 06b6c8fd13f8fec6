# Reports: tables and figures under <dir>; index.md ties them together. The default is the run's
# own folder (Hydra's run directory, or the job's folder of a sweep). A folder inside the
# project's committed reports/ is refused: `tumbench-publish <run folder>` copies a finished run there.
dir: ${hydra:runtime.output_dir}
# false: no per-run figures (faster; the tables, records and each episode's segments.csv and
# reference.csv are written either way, and so are a sweep's few aggregate figures).
figures: true
dpi: 120
# The reproduction study whose measurements the Fig. 13 report's "why the numbers differ" section
# quotes: the published one by default (a study of your own: its sweep folder's study.csv).
study_results: ${hydra:runtime.cwd}/reports/reproduction_study/study.csv
# The tuning sweep whose oracle of the paper's method the Fig. 13 report's "Upper bound over the
# unstated choices" quotes: the published one by default (one of your own: its sweep_results.csv).
tuning_results: ${hydra:runtime.cwd}/reports/tuning/sweep_results.csv
