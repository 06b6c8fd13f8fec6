# TSSB, the Time Series Segmentation Benchmark (Ermshaus, Schaefer & Leser, "ClaSP: parameter-free
# time series segmentation", Data Mining and Knowledge Discovery 37, 2023): 75 univariate series
# built from UCR/UEA classification data sets by concatenating the series of one class after
# another, with the change points at the joins and a window-size hint per series. BSD 3-clause.
#
# Every file is pinned to ermshaua/time-series-segmentation-benchmark at commit
# e0c7a1f6cee6874e60cbacd3b8601f2de259606e (path tssb/datasets/) and verified by size, sha256 and
# git blob id, sha1(b"blob <size>\0" + content), the ids of that commit's tree.
# `name` is the file's path inside the download cache and inside a local mirror directory
# (<mirror>/tssb/<name>, or <mirror>/<name> when the mirror is the dataset folder itself).
#
# What is read (pipeline/datasets/tssb.py, pipeline/parsers/tssb.py):
#   datasets/<series>.txt   one value per line                  -> Episode.motion, one column `value`
#   datasets/desc.txt       <series>,<window size>,<cp1>,<cp2>,... -> the reference and episode metadata
# A change point c is the 0-based index of the first value of a new segment (0 < c < length).
# Not read: datasets/properties.txt (per-segment class labels) and tssb.csv.zip (the same series).
name: tssb
description: TSSB, 75 univariate series from the UCR/UEA archive with their change points (one annotator)
homepage: https://github.com/ermshaua/time-series-segmentation-benchmark
parser: pipeline.datasets.tssb.TSSB
mirror_subdir: tssb
# The series have no clock: one sample per time step. Every length and margin is in samples.
fps: 1.0
units: z-normalised values (each class's series z-scored before concatenation)
# The reference: one label stream, the index of the segment a sample belongs to (0, 1, 2, ...),
# from desc.txt's change points; a reference segment is a maximal run of one index.
label_streams: [segment]
# The description file every episode's reference and metadata come from.
desc_file: datasets/desc.txt
# Metadata each episode carries (Episode.metadata); a segmenter parameter whose value is
# episode:<key> reads it (pipeline/episode.py).
episode_metadata:
  window_size: the window-size hint of desc.txt (samples), for segmenters that need a window given
  n_segments: the number of reference segments (change points + 1), for the "known number of segments" setting
  n_change_points: the number of reference change points
files:
  - name: datasets/desc.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/desc.txt
    size: 2164
    sha256: edcfa27e821c3a83017a717993e79c9eb6b30d2a5b9f2d2598a41c215e4bb5e9
    git_blob: bf36f55237da0654c3530437c8e8fba966bfa627
    note: "one line per series, name,window_size,cp1,cp2,... (change points as 0-based sample offsets)"
  - name: datasets/Adiac.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/Adiac.txt
    size: 13422
    sha256: f047195642117b79752b70a93257342d6e3937d231301065345be330a445545a
    git_blob: cf0cca9bc439af7c8212b339e1adfc5ca21c4e24
  - name: datasets/ArrowHead.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/ArrowHead.txt
    size: 14276
    sha256: 66301da848daba5cc1593597a56d235f2a3e0cb4407cc4f5eab919b9bfe6f60f
    git_blob: 83bf4987d2d19a789fd040a6900055901d2c085e
  - name: datasets/Beef.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/Beef.txt
    size: 13303
    sha256: 35aa1b91d74681c1d79d64fe67d2f5184ed90a549227a5402af436374dc404f1
    git_blob: 2baf6d1df1d61815e3e4fcdee92890824e4b47bf
  - name: datasets/BeetleFly.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/BeetleFly.txt
    size: 24355
    sha256: f1caf66753b0b0308b39dac4dec3c4de3a88f32a70dd9875a1eaa8be027d9192
    git_blob: f0b5af59d534b3a12678c2b27bda0519091dad77
  - name: datasets/BirdChicken.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/BirdChicken.txt
    size: 24348
    sha256: d75e9c029920af4df595d8001b1589c5b49517b982d91c68d18ef69932707699
    git_blob: b74f5bd07727a0b06af2164a5b89e333c78613ee
  - name: datasets/Car.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/Car.txt
    size: 20543
    sha256: 5c3d323961379efe2fb0e87ae411a4e7bb55d24e0c4b433595ffe6aa4f196f95
    git_blob: dff7d09168c64b56536945e84ad21163b02ec56e
  - name: datasets/CBF.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/CBF.txt
    size: 9168
    sha256: 19ae44c0e400dd30cc4c4bb64cbba55b01ea6890949e51fe005778693b9c89f7
    git_blob: 3015c977a14ba5645d6e60902b58f384a5f853c0
  - name: datasets/Chinatown.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/Chinatown.txt
    size: 2283
    sha256: f1c75f9d6b1115166753df421fd3c4626b35a9bfa1d2a21413fc1f5f7f948204
    git_blob: e7e79d3923a869dbaa61425c60fe6dafc5d8f471
  - name: datasets/ChlorineConcentration.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/ChlorineConcentration.txt
    size: 75230
    sha256: 50bbbb9184bf820a1897c076e03929bf20bd7b8aaa934931e7d09c0f45d0a7ab
    git_blob: 338313f6386d6b2737c207b5275ccd8cc1534e55
  - name: datasets/CinCECGTorso.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/CinCECGTorso.txt
    size: 68059
    sha256: 94dd4ed91fb7b88b3db7138f1ed5ce3511d46342c3b8f2eeb997b1ff25687544
    git_blob: 6f313e7410aa09c8932a9adc56cac496d1efa3c7
  - name: datasets/Coffee.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/Coffee.txt
    size: 9428
    sha256: 5bc87c2eeb0c3abff72ec9e623237602a8ce90f14883e03eb0471f64cbf3849c
    git_blob: 0e8ccee364393245ed993881ba24ffbf72a1c621
  - name: datasets/Computers.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/Computers.txt
    size: 109870
    sha256: 18880c984543dcf1266082c26a0efee54780284bf1b1e01e79e5d8dd9d944071
    git_blob: 98340184c242a83ef4201ba5633e97f42dfb3cc2
  - name: datasets/CricketX.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/CricketX.txt
    size: 29508
    sha256: 0c13a97d89843d7af99c85baf66137298a9b0d559b032e1e2635a1a27059e7c9
    git_blob: 3be6e62cac1f0dd0e52b286a26bf960fb4edd6e9
  - name: datasets/CricketY.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/CricketY.txt
    size: 28965
    sha256: 60653e612324b25f18ef2881b40c2ca3abf2586e447dbb0263b001a0900c0524
    git_blob: 6c5a65e86e58c00ba5a45f94adf89dfe156b84ca
  - name: datasets/CricketZ.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/CricketZ.txt
    size: 25922
    sha256: 01ccd033e1acab46db26b461301be775216b0c1287c1dd6d71d2984c20610d4d
    git_blob: 73ce37bdeeb364595918814bd76b4955ed5d446a
  - name: datasets/Crop.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/Crop.txt
    size: 198025
    sha256: 369c98f50d8d002e88e362108d3ffcaba3fa52886a3519c6980b4ece23a463d0
    git_blob: 9f7cc76db7ba03a9ef45c566495927d4b364e1d7
  - name: datasets/DiatomSizeReduction.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/DiatomSizeReduction.txt
    size: 12329
    sha256: 88dc7b2e84ba4accbe6bc1fcc71145635b5570146c586725d3184f645028a250
    git_blob: b3b6484ae2384bb01d6de719ffe9afc4dded2fe0
  - name: datasets/DistalPhalanxOutlineAgeGroup.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/DistalPhalanxOutlineAgeGroup.txt
    size: 13704
    sha256: fd9979014bf7ded6529d29e74dfc2b539ac5007b03b1793c4de9bca90c7e3518
    git_blob: 42c09c85c23738794a5e50ae43cf52e4a2507f24
  - name: datasets/DistalPhalanxTW.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/DistalPhalanxTW.txt
    size: 24629
    sha256: ab93d63ab7e9e6f7ce690db36374b4202a8fa3147abe8c9d5ce26958077657b4
    git_blob: 1ac71aa1d590d2768ffef4222a9575ebaaa9de83
  - name: datasets/DodgerLoopDay.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/DodgerLoopDay.txt
    size: 32900
    sha256: 2ab2f2b6c1112e73fa0b48996f0bc1eaf052621aa4851066a59579fe0acb4ee5
    git_blob: 5b86580bb1b1bbd59dd16990b6e8d35c9abb839d
  - name: datasets/ECG200.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/ECG200.txt
    size: 22552
    sha256: 1e98d67478360ff1ee80c6bfe1437cdc747427b58a2c6abe803baa6e567dc9d4
    git_blob: c1d6951ce59cd88797bc4b35e75accf093295dc0
  - name: datasets/ECGFiveDays.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/ECGFiveDays.txt
    size: 7477
    sha256: c6d1551aae560813f0c6da503490d6c99c1889205a42711af6fa1d98e2faab22
    git_blob: f52295f600b127dd76a21d9bf55e0847bb741b6a
  - name: datasets/EOGHorizontalSignal.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/EOGHorizontalSignal.txt
    size: 48785
    sha256: e53cc8f78a19953661568432cd09389a5e5f695e7403f47fa5248ffb1c5a81b6
    git_blob: 55aef35c8a79b9334520f5a08c1da4771b7edb68
  - name: datasets/EOGVerticalSignal.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/EOGVerticalSignal.txt
    size: 76369
    sha256: 06a842a0240f6f194974e509f1e7f6af7b6971429b3d31ea7e8f1a9a35ca10e5
    git_blob: a9109031f8eabeba46d411c5f6c9956070e21bf4
  - name: datasets/FaceAll.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/FaceAll.txt
    size: 87301
    sha256: d137c579673ab722188ca73757b44d774b6874ebd2c5330455027bb0e3ac9582
    git_blob: 057ca7ef679b7983542acbafc0e4d325f97ba28e
  - name: datasets/FaceFour.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/FaceFour.txt
    size: 80324
    sha256: 736e85321a82805d70bc3b3118858982632865028a7d957b6c8103bd4153c94d
    git_blob: f7f403d05b8d48933743f438cc3af7d0407cf778
  - name: datasets/FacesUCR.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/FacesUCR.txt
    size: 61694
    sha256: b37828860fdd6b5ef0f5dd1469fabe07fbfae96b843475112c9107558bd3a847
    git_blob: 4aa5d721edbafe680c69cb6f571b43dd2167ea5b
  - name: datasets/FiftyWords.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/FiftyWords.txt
    size: 50074
    sha256: 92c0ca558174efebeecc4d43b306ecd10d350e9843bdb04c18033a3041f26475
    git_blob: 7746afdd2b42ffb2cef3fc3718b364e081c52937
  - name: datasets/Fish.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/Fish.txt
    size: 96497
    sha256: 8fcf157e21e0272fe71fff97c7fbf7d1d934d84bfd624d27acb616cdbc071768
    git_blob: db8c009ca6709933267f80ea0d0632632d491cf1
  - name: datasets/FreezerRegularTrain.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/FreezerRegularTrain.txt
    size: 105333
    sha256: be25df8ae67d3c7b8e62d165a67fe8658b8ef0c4d2d6d8299bc04ebc9903d4f7
    git_blob: 148e3b844551427c65a28b8426baf20e82821bf4
  - name: datasets/Ham.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/Ham.txt
    size: 56854
    sha256: e5c80f41d27b89c7c961e7f472aeaf9af844d05ce857585bdee671f99fb8f5e4
    git_blob: b638440e35f7d3061aed157c8610804c0ca6a38a
  - name: datasets/Herring.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/Herring.txt
    size: 47624
    sha256: aace173b677ac2df719e016c5fd591c590866c6ca0086927f1b3d81d30c2c8cc
    git_blob: ed6d393beb7050f4802af157e7a5f6306cbf7a1a
  - name: datasets/GunPoint.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/GunPoint.txt
    size: 17941
    sha256: 52f8820406ec9730bf68d4b7bc6e8636bc75a6e5fe19a73e8dea8c0d390faef4
    git_blob: b159bdbe6e4a0d08ba118ce916002316eb1fe522
  - name: datasets/Haptics.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/Haptics.txt
    size: 55954
    sha256: bf9f0c07f9f761d452fea135718cd6b35c9f3aec031a9b86559ddb8cc3d7c6a5
    git_blob: 3d8d90d19d6035f51988463d73105e09e1775105
  - name: datasets/InlineSkate.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/InlineSkate.txt
    size: 46490
    sha256: db27d59ceb493dfb325b7912d3c9323fafd7bd4b2aacc69578f30533e133efcc
    git_blob: ff7eaeb275af7c5465ff52bd365bf866c3d826a7
  - name: datasets/InsectWingbeatSound.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/InsectWingbeatSound.txt
    size: 12463
    sha256: 1a1a340afc93ad14319d2a2c6b6b32bd931de0ffaa674194aca31594f9ce03be
    git_blob: b214aa9bfed745c3371ff7e57411174b70a120cf
  - name: datasets/ItalyPowerDemand.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/ItalyPowerDemand.txt
    size: 15198
    sha256: db422e3b78231abfee3a1859fa464b21d028e90709651578c0db30ff8fe6b175
    git_blob: b4b19309ae6c7c3d246ecc74eccacfa58339a834
  - name: datasets/LargeKitchenAppliances.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/LargeKitchenAppliances.txt
    size: 83384
    sha256: 9f5de45fbc3042736981bd20f6b0b32ce821c9ecafbfff17d885434f738d7fac
    git_blob: 90b2c44a710cf689754a8651dfd91e185e0c9698
  - name: datasets/Lightning2.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/Lightning2.txt
    size: 11582
    sha256: a8f85b3bc4bef60f0499622156b51de3563d000f505a91b6f020030078e5924b
    git_blob: 8624d51632b4c6728f221d8e9379a42e6c3b274f
  - name: datasets/Lightning7.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/Lightning7.txt
    size: 63358
    sha256: 7423673f015c91c11d0e180b9b0c8efff4f14d878d526956b3ac35e14c5b32bc
    git_blob: 91e32ecb54248aca37358c11e6a46ea9f7254983
  - name: datasets/Mallat.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/Mallat.txt
    size: 37959
    sha256: d2da8b3273fc439c9c277568fe53d38793d45f006b25c6a859f3953325331297
    git_blob: cb53d1ad115d6ef0439431db940d347f15361d5e
  - name: datasets/Meat.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/Meat.txt
    size: 32760
    sha256: cd26be8528e350385e51bd0411572c1f5052e03367021fb2b0dfbca571bff1ce
    git_blob: d1a61f50d16cf03b6b7cf45e0873c8ff300be1a5
  - name: datasets/MedicalImages.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/MedicalImages.txt
    size: 24146
    sha256: 4b61fb648a4302f05d41a83df12d0901aba601fd304a67c874a63305b021b1b8
    git_blob: a8a925a71f8f8912127646c9755a08921358d34f
  - name: datasets/MelbournePedestrian.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/MelbournePedestrian.txt
    size: 46714
    sha256: bf78729663522c84557c0cead35b7541db563da5db612cdb9e7a972dc9e807ff
    git_blob: 810476d990ac5d2f7476aaa2ec9015ddb0558c90
  - name: datasets/MiddlePhalanxOutlineAgeGroup.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/MiddlePhalanxOutlineAgeGroup.txt
    size: 98426
    sha256: 0ce121709b6386712d43b6cff882cbf79fbc0d691e30ce46d3e37fb22a77e3d7
    git_blob: c3e94a32d0c0a162a117db6238377bb0079568f3
  - name: datasets/MiddlePhalanxOutlineCorrect.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/MiddlePhalanxOutlineCorrect.txt
    size: 75778
    sha256: c159964ebae5d690e5e6f06bc8ec9506f8d30d92dab5b086b27ba2e5254b4a3b
    git_blob: a509356d809a30ac8aa97b3bbc0083682b0be6f3
  - name: datasets/MiddlePhalanxTW.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/MiddlePhalanxTW.txt
    size: 64230
    sha256: 6cbe8244efac74d82219e2742712139e581667be30dd8b43be6667e7331479c4
    git_blob: 20ec3b2d598fbb3dc16dfc24a973c32fec9acf3a
  - name: datasets/MoteStrain.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/MoteStrain.txt
    size: 15921
    sha256: 3699130f501477e4630cfec9c84305bda80726c7162c740131104b7de3949d5a
    git_blob: d55612318db934a250eda0b16538db4fe228445c
  - name: datasets/NonInvasiveFetalECGThorax1.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/NonInvasiveFetalECGThorax1.txt
    size: 119447
    sha256: 398e0477a1d42d6c11f005d332ade8a25d78a934006b171fc932a3631c3cc333
    git_blob: e20987ce90303fd3f52340e280e251258dcd1377
  - name: datasets/NonInvasiveFetalECGThorax2.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/NonInvasiveFetalECGThorax2.txt
    size: 135895
    sha256: daa40c3b6b803b07963aaac3b6652918b967adaf39b66e60ca0656f3e35e136e
    git_blob: 8b6d1198294978b3bb2e912feab67cc1d728ce05
  - name: datasets/OliveOil.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/OliveOil.txt
    size: 71238
    sha256: 77fb3554f8302b66eb70ae3475d39e67bd41d63e1df44915366a8eae892ca3d1
    git_blob: 070641ebb8a83a9210cfa687674aa6fb0f20c59f
  - name: datasets/OSULeaf.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/OSULeaf.txt
    size: 19777
    sha256: c756bc8922f19aa151daa02fbfd00b333056be1d8038a5b90da85dc3202fe1d1
    git_blob: d68b389aa9358877ca346e2f71df40afa24539e4
  - name: datasets/Plane.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/Plane.txt
    size: 36014
    sha256: 80cfcbd612ad645c83b4dfd26f8f14c69e3de75f2af758051d2c7e96ac68aaef
    git_blob: 03dd8d775a2e512bbcc75ca5d8b6744587955c3b
  - name: datasets/ProximalPhalanxOutlineAgeGroup.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/ProximalPhalanxOutlineAgeGroup.txt
    size: 38059
    sha256: 3d2b4222ff0abe73ea0c25dd954b4d99698d0d4cedc111ce82984bec4542784e
    git_blob: f88a547fd5757c2225645669b95e0031545d363f
  - name: datasets/ProximalPhalanxOutlineCorrect.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/ProximalPhalanxOutlineCorrect.txt
    size: 56999
    sha256: 75089067a4a5ddcb278ea122ba19114e8fd2ac64586f99f33a9167fcafd3ad9e
    git_blob: 637cca979c6295d3c81d43ee81bb480672b8ad17
  - name: datasets/ProximalPhalanxTW.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/ProximalPhalanxTW.txt
    size: 38204
    sha256: 97d350370ce77915b62889111f7014b291322f35d147a30978a1284557db2e46
    git_blob: 0351ae33f605de5d88ab1fb4a7e2d75de008f005
  - name: datasets/ShapesAll.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/ShapesAll.txt
    size: 60480
    sha256: 87fe7050cff72922f618f6edfdec836104b3e6d28d988263fee2fe5dddfdf1fd
    git_blob: 5283981f8d7b385ccce8e7d811d968fc3ad4e505
  - name: datasets/ShapeletSim.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/ShapeletSim.txt
    size: 23769
    sha256: c835d0a31fbd5569b1cf5ab4379e4b37f40054f83fbc0df54852840292196f9e
    git_blob: 34559c17498dccb414b599dcb69dddfb18e025f8
  - name: datasets/SonyAIBORobotSurface1.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/SonyAIBORobotSurface1.txt
    size: 13209
    sha256: 7c451be0b4f9691eb0921012c377e6fd529d2b75c5bcbaf142aa256dcacc2be5
    git_blob: 004bcc43b4d4f0ad96112fc624daafb2086ede09
  - name: datasets/SonyAIBORobotSurface2.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/SonyAIBORobotSurface2.txt
    size: 16707
    sha256: b39aedbdae0ac6daf41ffa2c0ff596feb967b14c01dbfb25a78f83c45164d2e2
    git_blob: 775c2296f88f28e0442287929af8009df6996840
  - name: datasets/Strawberry.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/Strawberry.txt
    size: 56692
    sha256: 6451e5ba1f0299747069842ee863f7795a1eaf5bcc2f00700a11263a6d54216d
    git_blob: 2b568205265df456edbc5abda1cd3826bf52fab8
  - name: datasets/SwedishLeaf.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/SwedishLeaf.txt
    size: 41496
    sha256: 5a3ccc9e9d65c3c1967f3b860b4624f2f7ad456de9d276c67e0d24d52894673b
    git_blob: b7d81128c8725cf4fb82f2ce233520cb68a1cdb4
  - name: datasets/Symbols.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/Symbols.txt
    size: 17926
    sha256: 26d5f16ce2657179d04d8affb7fe49471c45f8720a041e70030ecd7d4cfdfc6f
    git_blob: 0d5a185de20bd7b415853b2e3f7b601f088e755c
  - name: datasets/SyntheticControl.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/SyntheticControl.txt
    size: 35588
    sha256: d35ce26fbb2afde90e5cf1970568834de89db7478b96f89ecc62ded16c671cae
    git_blob: cb52dba6568d809959b93a74e629511dded015fb
  - name: datasets/ToeSegmentation1.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/ToeSegmentation1.txt
    size: 26539
    sha256: 985cc8244726dbb73c8e7b8b04c8cd9d6ecde3ba4d0affbc6c1bedbd3695f9fb
    git_blob: 678ee649afbb8bcdfdf8a4585767bb5cf6a8b64e
  - name: datasets/ToeSegmentation2.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/ToeSegmentation2.txt
    size: 29594
    sha256: 0330226c6b1b3739fc026c99d32e7dcb4445b7dce1fb5c4d0e8de41ecce42629
    git_blob: 1ad13d5385ec8265fe5ef1806d0ef8ce4199a689
  - name: datasets/Trace.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/Trace.txt
    size: 47410
    sha256: 331a691056622fb83ab812a64d587222816e92aedd6dcd8fa2205968287227de
    git_blob: 2d7a12816ba477daf607a18a6cbfcf7e10570b44
  - name: datasets/TwoLeadECG.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/TwoLeadECG.txt
    size: 4441
    sha256: 5ecd8df861090523830c8708adb8c1dfd45e8d18e47f3e29153d3d6e6c07aaa2
    git_blob: 768a9686bec041456df062196543bfffd6356f64
  - name: datasets/UMD.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/UMD.txt
    size: 17015
    sha256: 87a51d60022eac0b6ccc159f629721ef6b56fb701148d9fb499adef9a1dd75c7
    git_blob: b4088f706d125d1acb7e3c5d8cb1d2cd86623158
  - name: datasets/UWaveGestureLibraryAll.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/UWaveGestureLibraryAll.txt
    size: 80398
    sha256: fcd2c128fde018b17b1211c4d8df2ea4381767ab26411cfd8314fdd4317e9be6
    git_blob: 90c8c28fb564492bf45b588f0d09bfaeb4474abe
  - name: datasets/UWaveGestureLibraryX.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/UWaveGestureLibraryX.txt
    size: 26808
    sha256: c9da7a3d5b77b8d51fb358d1e38b0f9d4b5ad46af23ab11be9feda9ede0644c2
    git_blob: 28d2fd617895de12412ab17475b50ee85bda20fc
  - name: datasets/UWaveGestureLibraryY.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/UWaveGestureLibraryY.txt
    size: 26782
    sha256: 87f78494a36066f344d913d8a82e559ab452c8d828a58599ab666f473eb5a2d7
    git_blob: 4c1ddc9ba7ead86aee32a552b4c7b126e005512e
  - name: datasets/UWaveGestureLibraryZ.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/UWaveGestureLibraryZ.txt
    size: 26773
    sha256: b9740450ab369b8198435c7f8f4313f93f3c9d1aa1dd3973ff4aa54f5cb55125
    git_blob: 1fc700ae48e766b382001c3a9d7f0f4f4ca062e0
  - name: datasets/WordSynonyms.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/WordSynonyms.txt
    size: 23089
    sha256: 12ae8f7939249e8dfbb53cf6c042c49b091ba79e4bfe369027819ec7733f3e82
    git_blob: a69bce0fd048282854320cab5268a4ba7fc254b8
  - name: datasets/Yoga.txt
    url: https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/e0c7a1f6cee6874e60cbacd3b8601f2de259606e/tssb/datasets/Yoga.txt
    size: 151611
    sha256: 140362068cb21ef0f7837d59dd38c1847eda08e828deab0422590ae51f8bfae5
    git_blob: 8bf599314df472edfc94d7b9af0a8a818d97b1e9
# One episode per series, named as in desc.txt. frames: values in the series file;
# n_segments: change points of desc.txt + 1 (both checked on load).
episodes:
  - name: Adiac
    series: datasets/Adiac.txt
    frames: 1408
    n_segments: 4
  - name: ArrowHead
    series: datasets/ArrowHead.txt
    frames: 1506
    n_segments: 2
  - name: Beef
    series: datasets/Beef.txt
    frames: 1410
    n_segments: 2
  - name: BeetleFly
    series: datasets/BeetleFly.txt
    frames: 2560
    n_segments: 2
  - name: BirdChicken
    series: datasets/BirdChicken.txt
    frames: 2560
    n_segments: 2
  - name: Car
    series: datasets/Car.txt
    frames: 2163
    n_segments: 4
  - name: CBF
    series: datasets/CBF.txt
    frames: 960
    n_segments: 3
  - name: Chinatown
    series: datasets/Chinatown.txt
    frames: 240
    n_segments: 1
  - name: ChlorineConcentration
    series: datasets/ChlorineConcentration.txt
    frames: 7801
    n_segments: 2
  - name: CinCECGTorso
    series: datasets/CinCECGTorso.txt
    frames: 7169
    n_segments: 3
  - name: Coffee
    series: datasets/Coffee.txt
    frames: 1000
    n_segments: 2
  - name: Computers
    series: datasets/Computers.txt
    frames: 11250
    n_segments: 2
  - name: CricketX
    series: datasets/CricketX.txt
    frames: 3092
    n_segments: 5
  - name: CricketY
    series: datasets/CricketY.txt
    frames: 3074
    n_segments: 5
  - name: CricketZ
    series: datasets/CricketZ.txt
    frames: 2717
    n_segments: 5
  - name: Crop
    series: datasets/Crop.txt
    frames: 20700
    n_segments: 9
  - name: DiatomSizeReduction
    series: datasets/DiatomSizeReduction.txt
    frames: 1293
    n_segments: 3
  - name: DistalPhalanxOutlineAgeGroup
    series: datasets/DistalPhalanxOutlineAgeGroup.txt
    frames: 1430
    n_segments: 2
  - name: DistalPhalanxTW
    series: datasets/DistalPhalanxTW.txt
    frames: 2580
    n_segments: 3
  - name: DodgerLoopDay
    series: datasets/DodgerLoopDay.txt
    frames: 3456
    n_segments: 1
  - name: ECG200
    series: datasets/ECG200.txt
    frames: 2400
    n_segments: 2
  - name: ECGFiveDays
    series: datasets/ECGFiveDays.txt
    frames: 782
    n_segments: 2
  - name: EOGHorizontalSignal
    series: datasets/EOGHorizontalSignal.txt
    frames: 5155
    n_segments: 4
  - name: EOGVerticalSignal
    series: datasets/EOGVerticalSignal.txt
    frames: 8014
    n_segments: 6
  - name: FaceAll
    series: datasets/FaceAll.txt
    frames: 9170
    n_segments: 7
  - name: FaceFour
    series: datasets/FaceFour.txt
    frames: 8400
    n_segments: 4
  - name: FacesUCR
    series: datasets/FacesUCR.txt
    frames: 6483
    n_segments: 7
  - name: FiftyWords
    series: datasets/FiftyWords.txt
    frames: 5196
    n_segments: 4
  - name: Fish
    series: datasets/Fish.txt
    frames: 10124
    n_segments: 7
  - name: FreezerRegularTrain
    series: datasets/FreezerRegularTrain.txt
    frames: 11286
    n_segments: 4
  - name: Ham
    series: datasets/Ham.txt
    frames: 5870
    n_segments: 4
  - name: Herring
    series: datasets/Herring.txt
    frames: 4992
    n_segments: 1
  - name: GunPoint
    series: datasets/GunPoint.txt
    frames: 1875
    n_segments: 2
  - name: Haptics
    series: datasets/Haptics.txt
    frames: 5868
    n_segments: 3
  - name: InlineSkate
    series: datasets/InlineSkate.txt
    frames: 4821
    n_segments: 3
  - name: InsectWingbeatSound
    series: datasets/InsectWingbeatSound.txt
    frames: 1280
    n_segments: 4
  - name: ItalyPowerDemand
    series: datasets/ItalyPowerDemand.txt
    frames: 1608
    n_segments: 2
  - name: LargeKitchenAppliances
    series: datasets/LargeKitchenAppliances.txt
    frames: 8436
    n_segments: 3
  - name: Lightning2
    series: datasets/Lightning2.txt
    frames: 1194
    n_segments: 2
  - name: Lightning7
    series: datasets/Lightning7.txt
    frames: 6539
    n_segments: 5
  - name: Mallat
    series: datasets/Mallat.txt
    frames: 3968
    n_segments: 4
  - name: Meat
    series: datasets/Meat.txt
    frames: 3360
    n_segments: 3
  - name: MedicalImages
    series: datasets/MedicalImages.txt
    frames: 2474
    n_segments: 2
  - name: MelbournePedestrian
    series: datasets/MelbournePedestrian.txt
    frames: 4896
    n_segments: 7
  - name: MiddlePhalanxOutlineAgeGroup
    series: datasets/MiddlePhalanxOutlineAgeGroup.txt
    frames: 10312
    n_segments: 5
  - name: MiddlePhalanxOutlineCorrect
    series: datasets/MiddlePhalanxOutlineCorrect.txt
    frames: 7940
    n_segments: 4
  - name: MiddlePhalanxTW
    series: datasets/MiddlePhalanxTW.txt
    frames: 6720
    n_segments: 1
  - name: MoteStrain
    series: datasets/MoteStrain.txt
    frames: 1680
    n_segments: 2
  - name: NonInvasiveFetalECGThorax1
    series: datasets/NonInvasiveFetalECGThorax1.txt
    frames: 12420
    n_segments: 6
  - name: NonInvasiveFetalECGThorax2
    series: datasets/NonInvasiveFetalECGThorax2.txt
    frames: 14107
    n_segments: 7
  - name: OliveOil
    series: datasets/OliveOil.txt
    frames: 7410
    n_segments: 3
  - name: OSULeaf
    series: datasets/OSULeaf.txt
    frames: 2080
    n_segments: 3
  - name: Plane
    series: datasets/Plane.txt
    frames: 3780
    n_segments: 7
  - name: ProximalPhalanxOutlineAgeGroup
    series: datasets/ProximalPhalanxOutlineAgeGroup.txt
    frames: 4000
    n_segments: 3
  - name: ProximalPhalanxOutlineCorrect
    series: datasets/ProximalPhalanxOutlineCorrect.txt
    frames: 6000
    n_segments: 4
  - name: ProximalPhalanxTW
    series: datasets/ProximalPhalanxTW.txt
    frames: 4000
    n_segments: 4
  - name: ShapesAll
    series: datasets/ShapesAll.txt
    frames: 6400
    n_segments: 5
  - name: ShapeletSim
    series: datasets/ShapeletSim.txt
    frames: 2500
    n_segments: 1
  - name: SonyAIBORobotSurface1
    series: datasets/SonyAIBORobotSurface1.txt
    frames: 1400
    n_segments: 2
  - name: SonyAIBORobotSurface2
    series: datasets/SonyAIBORobotSurface2.txt
    frames: 1755
    n_segments: 2
  - name: Strawberry
    series: datasets/Strawberry.txt
    frames: 5947
    n_segments: 4
  - name: SwedishLeaf
    series: datasets/SwedishLeaf.txt
    frames: 4352
    n_segments: 4
  - name: Symbols
    series: datasets/Symbols.txt
    frames: 1889
    n_segments: 4
  - name: SyntheticControl
    series: datasets/SyntheticControl.txt
    frames: 3750
    n_segments: 5
  - name: ToeSegmentation1
    series: datasets/ToeSegmentation1.txt
    frames: 2770
    n_segments: 2
  - name: ToeSegmentation2
    series: datasets/ToeSegmentation2.txt
    frames: 3086
    n_segments: 2
  - name: Trace
    series: datasets/Trace.txt
    frames: 5086
    n_segments: 3
  - name: TwoLeadECG
    series: datasets/TwoLeadECG.txt
    frames: 471
    n_segments: 2
  - name: UMD
    series: datasets/UMD.txt
    frames: 1800
    n_segments: 1
  - name: UWaveGestureLibraryAll
    series: datasets/UWaveGestureLibraryAll.txt
    frames: 8459
    n_segments: 5
  - name: UWaveGestureLibraryX
    series: datasets/UWaveGestureLibraryX.txt
    frames: 2818
    n_segments: 5
  - name: UWaveGestureLibraryY
    series: datasets/UWaveGestureLibraryY.txt
    frames: 2818
    n_segments: 5
  - name: UWaveGestureLibraryZ
    series: datasets/UWaveGestureLibraryZ.txt
    frames: 2818
    n_segments: 5
  - name: WordSynonyms
    series: datasets/WordSynonyms.txt
    frames: 2395
    n_segments: 3
  - name: Yoga
    series: datasets/Yoga.txt
    frames: 15974
    n_segments: 2
