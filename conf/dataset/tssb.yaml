# TSSB, the Time Series Segmentation Benchmark (datasets/tssb.yaml lists its 75 series and checksums).
# Built by the class the manifest's `parser:` names (TSSB): the one place it is named.
# Univariate: an episode's X is n x 1 (column `value`), at 1 sample per step (no clock).
_target_: pipeline.datasets.load_dataset
manifest: tssb
# A local directory holding the source files, used instead of the network (same verification).
# Either the dataset folder itself or a folder holding tssb/. Default: TUMBENCH_DATA_MIRROR,
# else none (download). dataset.mirror=null switches the mirror off, even when the variable is set.
mirror: ${oc.env:TUMBENCH_DATA_MIRROR,null}
# Where downloads go; null = datasets/cache/tssb/ in the project.
download_dir: null
# The old name of download_dir (renamed: the top-level cache_dir is the stage cache): a path
# given here is used as download_dir, with a warning.
cache_dir: renamed
progress: true
# The longest one file's download may take in all, retries included, in seconds (null: no limit).
download_deadline_s: 1800
# Episodes to run (null = all 75 series of the manifest, e.g. Adiac ArrowHead ... Yoga).
# An experiment may name them per dataset (experiment.episodes.<manifest name>, also when
# dataset.manifest is a path to a manifest); an override of dataset.episodes wins over both.
episodes: ${oc.select:experiment.episodes.${tumbench_manifest_name:${dataset.manifest}},null}
# The one label stream: a reference segment is a maximal run of one segment index, cut at the
# change points of desc.txt (one annotator).
reference_streams: segment
# Keep every n-th value (1 keeps all). Episode metadata (window_size) stays in original samples.
stride: 1
