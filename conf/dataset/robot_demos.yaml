# KUKA kinesthetic demonstrations (datasets/robot_demos.yaml lists sources, checksums, the file
# layout and frame rate of each task, and the 18 demonstrations).
# Built by the class the manifest's `parser:` names (RobotDemos): the one place it is named.
_target_: pipeline.datasets.load_dataset
manifest: robot_demos
# A local directory holding the source files, used instead of the network (same verification).
# Either the dataset folder itself or a folder holding robot-demos/. Default: TUMBENCH_DATA_MIRROR,
# else none (download). dataset.mirror=null switches the mirror off, even when the variable is set.
mirror: ${oc.env:TUMBENCH_DATA_MIRROR,null}
# Where downloads go; null = datasets/cache/robot_demos/ in the project.
download_dir: null
# The old name of download_dir (renamed: the top-level cache_dir is the stage cache): a path
# given here is used as download_dir, with a warning.
cache_dir: renamed
progress: true
# The longest one file's download may take in all, retries included, in seconds (null: no limit).
download_deadline_s: 1800
# Episodes to run (null = all 18: grating-01..12, wiping-1..4, peeling-1..2).
# An experiment may name them per dataset (experiment.episodes.<manifest name>, also when
# dataset.manifest is a path to a manifest); an override of dataset.episodes wins over both.
episodes: ${oc.select:experiment.episodes.${tumbench_manifest_name:${dataset.manifest}},null}
# The one label stream: a reference segment is a maximal run of one state.
reference_streams: state
# Keep every 10th frame: the recordings run at about 100 Hz, the paper's robot demonstration at
# 10 Hz (579 frames). At 100 Hz the paper's K sweep on one grating demonstration (2955 frames)
# takes minutes and on peeling (13820 frames) far longer; stride: 1 keeps every frame.
stride: 10
