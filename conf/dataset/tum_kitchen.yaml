# TUM Kitchen Data Set (datasets/tum_kitchen.yaml lists its sources, checksums and episodes).
# Built by the class the manifest's `parser:` names (TumKitchen): the one place it is named.
_target_: pipeline.datasets.load_dataset
manifest: tum_kitchen
# A local directory holding the source files, used instead of the network (same verification).
# Either the dataset folder itself or a folder holding tum-kitchen/. Default: TUMBENCH_DATA_MIRROR,
# else none (download). dataset.mirror=null switches the mirror off, even when the variable is set.
mirror: ${oc.env:TUMBENCH_DATA_MIRROR,null}
# Where downloads go; null = datasets/cache/tum_kitchen/ in the project.
download_dir: null
# The old name of download_dir (renamed: the top-level cache_dir is the stage cache): a path
# given here is used as download_dir, with a warning.
cache_dir: renamed
progress: true
# The longest one file's download may take in all, retries included, in seconds (null: no limit).
download_deadline_s: 1800
# Episodes to run (null = all 19 labelled episodes of the manifest).
# An experiment may name them per dataset (experiment.episodes.<manifest name>, also when
# dataset.manifest is a path to a manifest); an override of dataset.episodes wins over both.
episodes: ${oc.select:experiment.episodes.${tumbench_manifest_name:${dataset.manifest}},null}
# Which label streams define the reference segments: union | hands | lefthand | righthand | trunk.
reference_streams: union
# Motion and labels may differ by this many frames (trailing frames of the longer are dropped,
# recorded in provenance); more is an error.
max_length_mismatch: 1
# Keep every n-th frame of motion and labels (the frame rate drops by as much); 1 keeps all.
stride: 1
# positions (the paper's): 28 joint positions by forward kinematics | angles: root position and
# the 84 rotation channels, each unwrapped along the episode (no forward kinematics, no skeleton).
representation: positions
# Bone offsets for forward kinematics of the headerless motion files: a BVH file of the manifest,
# or a path to a local BVH with the same joints and channels; null = the hierarchy the manifest
# names (poses_0-0.bvh, the subject of 0-0). Recorded per episode in provenance and the report.
skeleton: null
# Compare an episode's further poses sources with the one used (0-0: poses_0-0.bvh against rows
# [0, 1241) of poses_train.bvh) to print precision; a difference is an error naming where.
cross_check: true
# Your own copy of a manifest file, read in place: {<file name>: <local path>}, e.g.
# dataset.local_files='{poses_train.bvh: /data/tum/poses_train.bvh}'. A copy whose checksum
# differs from the manifest's is used with a warning and marked "unverified input" (its sha256)
# in every record, report and MLflow run.
local_files: null
