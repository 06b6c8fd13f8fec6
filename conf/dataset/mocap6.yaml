# CMU mocap6 (datasets/mocap6.yaml lists its sources, checksums and the 6 sequences).
# Built by the class the manifest's `parser:` names (Mocap6): the one place it is named.
_target_: pipeline.datasets.load_dataset
manifest: mocap6
# A local directory holding the source files, used instead of the network (same verification).
# Either the dataset folder itself or a folder holding mocap6/. Default: TUMBENCH_DATA_MIRROR,
# else none (download). dataset.mirror=null switches the mirror off, even when the variable is set.
mirror: ${oc.env:TUMBENCH_DATA_MIRROR,null}
# Where downloads go; null = datasets/cache/mocap6/ in the project.
download_dir: null
# The old name of download_dir (renamed: the top-level cache_dir is the stage cache): a path
# given here is used as download_dir, with a warning.
cache_dir: renamed
progress: true
# The longest one file's download may take in all, retries included, in seconds (null: no limit).
download_deadline_s: 1800
# Episodes to run (null = all 6 sequences: 13_29 13_30 13_31 14_06 14_14 14_20).
# An experiment may name them per dataset (experiment.episodes.<manifest name>, also when
# dataset.manifest is a path to a manifest); an override of dataset.episodes wins over both.
episodes: ${oc.select:experiment.episodes.${tumbench_manifest_name:${dataset.manifest}},null}
# The one label stream: a reference segment is a maximal run of one action.
reference_streams: action
# Keep every n-th frame of motion and labels (the frame rate drops by as much); 1 keeps all.
stride: 1
