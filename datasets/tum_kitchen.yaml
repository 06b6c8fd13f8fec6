# TUM Kitchen Data Set (Tenorth, Bandouch, Beetz, ICCV Workshops 2009): what tumbench reads.
#
# Every source file is pinned to a public GitHub repository at a fixed commit and verified by
# sha256 (when its bytes are known) and/or its git blob id, sha1(b"blob <size>\0" + content),
# which verifies a download without knowing its size beforehand.
# `name` is the file's path inside the download cache and inside a local mirror directory
# (<mirror>/<mirror_subdir>/<name>, or <mirror>/<name> when the mirror is the dataset folder itself).
# Row ranges are 0-based data rows (header excluded), half-open [start, stop).
name: tum_kitchen
description: TUM Kitchen Data Set, set-the-table episodes, 28 body parts x (x, y, z) in mm, 25 Hz
homepage: https://ias.in.tum.de/dokuwiki/software/kitchen-activity-data
parser: pipeline.datasets.tum_kitchen.TumKitchen
mirror_subdir: tum-kitchen
fps: 25.0
units: mm
label_streams: [lefthand, righthand, trunk]
label_vocabulary:
  lefthand: &hands [CarryingWhileLocomoting, Reaching, TakingSomething, LoweringAnObject, ReleasingGraspOfSomething, OpeningADoor, ClosingADoor, OpeningADrawer, ClosingADrawer]
  righthand: *hands
  trunk: [StandingStill, HumanWalkingProcess]
# Motion files without a BVH header ("BVH motion only"): one frame per line, the channel values
# of the BVH file `hierarchy` in its channel order (BEC's 6, then Zrotation Xrotation Yrotation of
# each joint in hierarchy order), nothing else. Forward kinematics takes the bone offsets of the
# skeleton chosen by dataset.skeleton (default: `hierarchy` itself, the subject of episode 0-0).
headerless_motion:
  poses_train.bvh: {hierarchy: poses_0-0.bvh}
  poses_test.bvh: {hierarchy: poses_0-0.bvh}
files:
  - name: labels_train.csv
    url: https://raw.githubusercontent.com/smajida/ActionRecognition-1/685ec026e81561e9412cab5cd1a2ca7d973c0f42/TUMKitchenDataset/labels_train.csv
    size: 1631205
    sha256: 33fa0e4f84cef6dffc2e72f0d2b1faa8d47267adc1bb0ef8f8e7e74cc2097ccf
    git_blob: 75dcd5e03011f122e962fb02e1cc3dcebe72236f
  - name: labels_test.csv
    url: https://raw.githubusercontent.com/smajida/ActionRecognition-1/685ec026e81561e9412cab5cd1a2ca7d973c0f42/TUMKitchenDataset/labels_test.csv
    size: 534277
    sha256: c6e1088605fe8c0c072bd17cf559d7b7af14eed5a9933d24af2cc866ac69a389
    git_blob: 8395d05c315c437065af423710393d7b69d6d81d
  - name: poses_0-0.bvh
    url: https://raw.githubusercontent.com/AndreiCostinescu/HMAR_Location/8ebb2a2ffa2c4ac0078e561311dbd365da93ecf2/Dataset/poses.bvh
    size: 1004107
    sha256: 7e0cfa3ac2cebfc0e4bd88907cbf3e23fb95110b76519db632cbc268d4638c35
    git_blob: d67d3828cc291d307db52184d2b3e9f17dadf4df
  - name: poses_train.bvh
    url: https://raw.githubusercontent.com/smajida/ActionRecognition-1/685ec026e81561e9412cab5cd1a2ca7d973c0f42/TUMKitchenDataset/poses_train.bvh
    git_blob: d98c724bf5f71a487ea4217903533a6cb8295b51
    note: headerless motion, 26059 lines x 87 numbers (about 21 MB), rows in the order of labels_train.csv; not in the CI mirror
  - name: poses_test.bvh
    url: https://raw.githubusercontent.com/smajida/ActionRecognition-1/685ec026e81561e9412cab5cd1a2ca7d973c0f42/TUMKitchenDataset/poses_test.bvh
    git_blob: 1d1974f2ca930127a950f5ef6a165762daa6538e
    note: headerless motion, 8557 lines x 87 numbers, rows in the order of labels_test.csv; not in the CI mirror
  - name: condensed/lefthand-0-0-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/lefthand-0-0-condensed.csv
    size: 664
    sha256: ae6ef624a212bc0b4799cccbbf78879400209a37ade73216f18f70fc2cb1825d
    git_blob: bb10c88211c1a306ae32f4727ad02aa98a91954d
  - name: condensed/lefthand-0-1-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/lefthand-0-1-condensed.csv
    size: 661
    sha256: e02edb8237098645665c2e2601e88391a040d7796a201eeb539ec50e9e997a9f
    git_blob: 76291492a558b1a43f65ad9340ca87058b93664f
  - name: condensed/lefthand-0-10-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/lefthand-0-10-condensed.csv
    size: 786
    sha256: 4d0e455dc78eacdda7cb3981d455b68697aa5b5e0a055c906b92783a05909832
    git_blob: a07144ffabf7cf83780550dec29bd1cccc076585
  - name: condensed/lefthand-0-11-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/lefthand-0-11-condensed.csv
    size: 528
    sha256: 8ee727880d1ec03c542eaa1be7c013cf87d11668ff9cea89cfb7ca7593d66129
    git_blob: 255feaa21140e99757ee1ae14f68fe6f492763d5
  - name: condensed/lefthand-0-12-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/lefthand-0-12-condensed.csv
    size: 571
    sha256: 349a54344bbcca75e45e93df0dded9768fdf024cd54fa098d292451051f4abb8
    git_blob: 8262a789cc07682bc326ea6d6eff5ec374f4eb53
  - name: condensed/lefthand-0-2-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/lefthand-0-2-condensed.csv
    size: 417
    sha256: 01626e856d3dac6f0ea28056d200b8b549726a531819a10c91c044bf18ab0805
    git_blob: daf2eaf44020dd2fb45df2bd952e43a999112818
  - name: condensed/lefthand-0-3-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/lefthand-0-3-condensed.csv
    size: 683
    sha256: 811442f928069eba38622b9cdfd8285b5c2b82eacd6aa4b816b518ce1880ba6c
    git_blob: 983edadcfba6a31dc87767f4580b2619753c85a7
  - name: condensed/lefthand-0-4-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/lefthand-0-4-condensed.csv
    size: 693
    sha256: 4a122935c1256de979b7e30b2e93d2b2d27d7eef22520f8cad53dd05b7762f84
    git_blob: 633e47be4a90ca9a3b877424f4b2b931ef054794
  - name: condensed/lefthand-0-6-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/lefthand-0-6-condensed.csv
    size: 698
    sha256: 3268cf6f790d21145a7c8a78f3029aff4f2a73bbb01d3a3740b53ac9c2c40aa8
    git_blob: 49c74b0d40601c1f82f44cbbc627c48d62299d86
  - name: condensed/lefthand-0-7-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/lefthand-0-7-condensed.csv
    size: 679
    sha256: 11dc5a598c0a7658b33859de43eeff3a68dc71aa42f5b8c0a125489a90155b89
    git_blob: 851878178d27aaa3c864969b886cd1f5b00f4d34
  - name: condensed/lefthand-0-8-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/lefthand-0-8-condensed.csv
    size: 673
    sha256: 2effc8c344b1014c417748dd2bb06faf2c0967f452ae2bda6c6e2c54fd81b6f6
    git_blob: e98b1f89822962d1751ddf83200b5065d4674ccb
  - name: condensed/lefthand-0-9-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/lefthand-0-9-condensed.csv
    size: 705
    sha256: 621b0707fedc7f6f913dc506c0588c7a891f2ba0cab6e6e40cf0e68441ee907f
    git_blob: 7bead2c1dd9a89583e80aa88fdc223f29e6c4e64
  - name: condensed/lefthand-1-0-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/lefthand-1-0-condensed.csv
    size: 536
    sha256: ebe73f6402d36298ce67b6f55bc1ef15a6e7fa67a4de1d01f6363727584224c9
    git_blob: 57eba3f02521cc4d3094d554d4bc51af1e344720
  - name: condensed/lefthand-1-1-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/lefthand-1-1-condensed.csv
    size: 461
    sha256: 1b15a4fbc6b55cd4b7b4b2cca8203b987bc3fffc12bbad699d2c1d0a0dc554d7
    git_blob: d9842a0ecb70c9b52b485fa077d7b6c950f11bd5
  - name: condensed/lefthand-1-2-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/lefthand-1-2-condensed.csv
    size: 461
    sha256: 1b15a4fbc6b55cd4b7b4b2cca8203b987bc3fffc12bbad699d2c1d0a0dc554d7
    git_blob: d9842a0ecb70c9b52b485fa077d7b6c950f11bd5
  - name: condensed/lefthand-1-3-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/lefthand-1-3-condensed.csv
    size: 577
    sha256: 8e0565ef9ff668ef45961cc844ed0c819dcb992bf4d150818f1e49029a176bff
    git_blob: f8628191aee7455414af75c587546694a4d67469
  - name: condensed/lefthand-1-4-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/lefthand-1-4-condensed.csv
    size: 461
    sha256: d9a251b7b26d0f4a7ceccc2a65c99166202a520914cd9fd7d2d3501cdfa1c752
    git_blob: 04658b4f29e83709b083d5a24cd0cbd2fac8941e
  - name: condensed/lefthand-1-5-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/lefthand-1-5-condensed.csv
    size: 3733
    sha256: 5de16015e17b5ab8e3dff888aea003c5c6791b4de4b6994a01c868d769f8e106
    git_blob: 5efc42955871a06f834eae8b6a4256ab74e8b172
  - name: condensed/lefthand-1-7-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/lefthand-1-7-condensed.csv
    size: 667
    sha256: e05cc150f6b51ab3e96525fd5f3b36b4174d3d7ff4e181299090c5ab14d9f40f
    git_blob: 9a6fd771a50c05d801b3ed880557302a49bffa2c
  - name: condensed/righthand-0-0-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/righthand-0-0-condensed.csv
    size: 773
    sha256: 3027047ee2aafa9637f60bb4ae61e1dd970047604dd0d6284adb0b2960447f7d
    git_blob: ceddf2339d8baaf97a50e2d37a49bb60b78c3d67
  - name: condensed/righthand-0-1-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/righthand-0-1-condensed.csv
    size: 700
    sha256: 5684b8950dbdc7460f56d68d74e05d510401ab722f8cd39bb53d17138f167d34
    git_blob: 678007c89f39301e41bc4d8dca250019b2779806
  - name: condensed/righthand-0-10-condensed-abstracted.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/righthand-0-10-condensed-abstracted.csv
    size: 324
    sha256: c32c1b2a99b9d255570a912189e2c8070b302486414ddb62808401e7e5e0c199
    git_blob: d233fb10fb830027bf6ea9167cc79b07dec92aab
  - name: condensed/righthand-0-10-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/righthand-0-10-condensed.csv
    size: 588
    sha256: 0265bb0e57dd6b235f53638ddce05fbe72ec59256979a2da90cd7e51124ca66c
    git_blob: bc5ce1c02c551ffe380754bd24e4875e6f66d0e8
  - name: condensed/righthand-0-11-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/righthand-0-11-condensed.csv
    size: 869
    sha256: 7e21e7d8d113a571e1320961321c23b263c990ac8154e4d087d25611f9835460
    git_blob: 137324082d9b839412b77fd61fea6dee2c717db1
  - name: condensed/righthand-0-12-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/righthand-0-12-condensed.csv
    size: 439
    sha256: b966f9a5682dca804da06962f6ddb8a389c0920512ce1d7b6f82a0526b07dafa
    git_blob: e7b41e6564613b77eb00344a5b0f6a221a14f094
  - name: condensed/righthand-0-2-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/righthand-0-2-condensed.csv
    size: 455
    sha256: 8f356fd26231f934e0c7ef2d48d7445ffc365028327564a48e810743427340a9
    git_blob: 5a67dc7e5935d05ce4a84ba68519a9ce7a964aa7
  - name: condensed/righthand-0-3-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/righthand-0-3-condensed.csv
    size: 843
    sha256: 8d30e49ffdc93631f26138b2aba7d47374b851649c365d659f7037050c3fc941
    git_blob: 14e19715c2f0fb936587c264d46d4ef6e84e0426
  - name: condensed/righthand-0-4-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/righthand-0-4-condensed.csv
    size: 881
    sha256: 4fc9ce878fea9eef7df611b66de53ef34c7467f7cd31410108eb1645ad0a11ce
    git_blob: 1b3c331de55b436309b0070f188c34b60ad71981
  - name: condensed/righthand-0-6-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/righthand-0-6-condensed.csv
    size: 812
    sha256: 6492294c5cba7b645fb6d0ccdf5ecea448b88ba1b058296f190db953dd34ce50
    git_blob: 4fa059d8f9192388d2640ecc2e1186805e0fc721
  - name: condensed/righthand-0-7-condensed-abstracted.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/righthand-0-7-condensed-abstracted.csv
    size: 560
    sha256: 56e06af1ead1cfafc90bd3cb4fb8a855eafa845ed1b312a6a2efbd90e8096dbd
    git_blob: faf31411b4975a965f1a00e700d8092e0f18cbd3
  - name: condensed/righthand-0-7-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/righthand-0-7-condensed.csv
    size: 884
    sha256: 96ff922a2e8c40873b49355dda43feb669b34845aec177481639cb5528890ab8
    git_blob: a86c5d37b1f29e7d4bdcf893a259e139fb62c376
  - name: condensed/righthand-0-8-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/righthand-0-8-condensed.csv
    size: 767
    sha256: 6e8e4a23a97e5f412524f970200de3f2bba84f1bba605623a60d40687858af38
    git_blob: 6e3ff803e2709bceea1f40546f9ce4fd6bb43fad
  - name: condensed/righthand-0-9-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/righthand-0-9-condensed.csv
    size: 799
    sha256: d866fc7c2ea79f89c6003b399839778d22490c0108d92f46244ab0a6bfc18a9f
    git_blob: a9bdee130277fad8e12a16f187a7d420659f12b4
  - name: condensed/righthand-1-0-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/righthand-1-0-condensed.csv
    size: 778
    sha256: 0198a7b8cd3366ccce1b43b1b4d3378887b4c36824dff38b3582dc6a7f5c7baf
    git_blob: 07010d82a87d1e8faf615d75e7db5c25e06886c0
  - name: condensed/righthand-1-1-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/righthand-1-1-condensed.csv
    size: 836
    sha256: a3c181d7b556991d4835c834aaf73e74c6474ae18c1e4214c648149d9e7cd962
    git_blob: 9d196a73cc3dbd9c9a44bb93693cd67b857432f8
  - name: condensed/righthand-1-2-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/righthand-1-2-condensed.csv
    size: 836
    sha256: a3c181d7b556991d4835c834aaf73e74c6474ae18c1e4214c648149d9e7cd962
    git_blob: 9d196a73cc3dbd9c9a44bb93693cd67b857432f8
  - name: condensed/righthand-1-3-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/righthand-1-3-condensed.csv
    size: 720
    sha256: f96d9f5fc0ed9532a421c25cff27914d8e3dc25ee32a7f2429ca916f0afa6650
    git_blob: 7d14e6a3bf9cc443b78ec309e37365d1c6a599ce
  - name: condensed/righthand-1-4-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/righthand-1-4-condensed.csv
    size: 819
    sha256: dd81e093a6665790c9c7609ee678b4d0a7d7db7edde5a14ae4385180fb362608
    git_blob: 2545e7e2bea64fa80c6ce998438d0020304e3896
  - name: condensed/righthand-1-5-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/righthand-1-5-condensed.csv
    size: 3033
    sha256: 543c7a42a07d5168814e6674dd2b314f29ebb19582aabada683a324e01eb4e87
    git_blob: 16f9df23ec9eea0aad67346ca26fa0e60b2f9b50
  - name: condensed/righthand-1-7-condensed.csv
    url: https://raw.githubusercontent.com/mtenorth/action_alignment/86d9f2d6d95bd7f0f67ca63539c1ed44809cea5d/data/TumKitchenData/righthand-1-7-condensed.csv
    size: 720
    sha256: f96d9f5fc0ed9532a421c25cff27914d8e3dc25ee32a7f2429ca916f0afa6650
    git_blob: 7d14e6a3bf9cc443b78ec309e37365d1c6a599ce
# One entry per labelled episode. labels: the file and its row range. poses: the sources of the
# motion, tried in order (the first that can be had is used; every further one that can be had is
# compared with it, value by value); rows default to the whole file. subject: set where the
# performer is known to differ from the skeleton's (0-0's) subject. paper_frames: the frame count the 2012
# paper gives, where it gives one. condensed: the collapsed label sequences that identify the block.
episodes:
  - name: '0-0'
    frames: 1241
    labels: {file: labels_train.csv, rows: [0, 1241]}
    poses:
      - {file: poses_0-0.bvh}
      - {file: poses_train.bvh, rows: [0, 1241]}
    condensed: [condensed/lefthand-0-0-condensed.csv, condensed/righthand-0-0-condensed.csv]
    paper_frames: 1241
  - name: '0-1'
    frames: 1276
    labels: {file: labels_train.csv, rows: [1241, 2517]}
    poses:
      - {file: poses_train.bvh, rows: [1241, 2517]}
    condensed: [condensed/lefthand-0-1-condensed.csv, condensed/righthand-0-1-condensed.csv]
  - name: '0-3'
    frames: 1901
    labels: {file: labels_train.csv, rows: [2517, 4418]}
    poses:
      - {file: poses_train.bvh, rows: [2517, 4418]}
    condensed: [condensed/lefthand-0-3-condensed.csv, condensed/righthand-0-3-condensed.csv]
  - name: '0-7'
    frames: 1480
    labels: {file: labels_train.csv, rows: [4418, 5898]}
    poses:
      - {file: poses_train.bvh, rows: [4418, 5898]}
    condensed: [condensed/lefthand-0-7-condensed.csv, condensed/righthand-0-7-condensed.csv]
  - name: '0-9'
    frames: 1656
    labels: {file: labels_train.csv, rows: [5898, 7554]}
    poses:
      - {file: poses_train.bvh, rows: [5898, 7554]}
    condensed: [condensed/lefthand-0-9-condensed.csv, condensed/righthand-0-9-condensed.csv]
  - name: '0-12'
    frames: 1135
    labels: {file: labels_train.csv, rows: [7554, 8689]}
    poses:
      - {file: poses_train.bvh, rows: [7554, 8689]}
    condensed: [condensed/lefthand-0-12-condensed.csv, condensed/righthand-0-12-condensed.csv]
    paper_frames: 1136
    subject: another person than the subject of 0-0 (no public file gives that person's bone offsets)
  - name: '1-0'
    frames: 2012
    labels: {file: labels_train.csv, rows: [8689, 10701]}
    poses:
      - {file: poses_train.bvh, rows: [8689, 10701]}
    condensed: [condensed/lefthand-1-0-condensed.csv, condensed/righthand-1-0-condensed.csv]
  - name: '1-1'
    frames: 1836
    labels: {file: labels_train.csv, rows: [10701, 12537]}
    poses:
      - {file: poses_train.bvh, rows: [10701, 12537]}
    condensed: [condensed/lefthand-1-1-condensed.csv, condensed/righthand-1-1-condensed.csv]
  - name: '1-2'
    frames: 1773
    labels: {file: labels_train.csv, rows: [12537, 14310]}
    poses:
      - {file: poses_train.bvh, rows: [12537, 14310]}
    condensed: [condensed/lefthand-1-2-condensed.csv, condensed/righthand-1-2-condensed.csv]
  - name: '1-3'
    frames: 1734
    labels: {file: labels_train.csv, rows: [14310, 16044]}
    poses:
      - {file: poses_train.bvh, rows: [14310, 16044]}
    condensed: [condensed/lefthand-1-3-condensed.csv, condensed/righthand-1-3-condensed.csv]
  - name: '1-4'
    frames: 1649
    labels: {file: labels_train.csv, rows: [16044, 17693]}
    poses:
      - {file: poses_train.bvh, rows: [16044, 17693]}
    condensed: [condensed/lefthand-1-4-condensed.csv, condensed/righthand-1-4-condensed.csv]
  - name: '1-5'
    frames: 6506
    labels: {file: labels_train.csv, rows: [17693, 24199]}
    poses:
      - {file: poses_train.bvh, rows: [17693, 24199]}
    condensed: [condensed/lefthand-1-5-condensed.csv, condensed/righthand-1-5-condensed.csv]
  - name: '1-7'
    frames: 1860
    labels: {file: labels_train.csv, rows: [24199, 26059]}
    poses:
      - {file: poses_train.bvh, rows: [24199, 26059]}
    condensed: [condensed/lefthand-1-7-condensed.csv, condensed/righthand-1-7-condensed.csv]
  - name: '0-2'
    frames: 957
    labels: {file: labels_test.csv, rows: [0, 957]}
    poses:
      - {file: poses_test.bvh, rows: [0, 957]}
    condensed: [condensed/lefthand-0-2-condensed.csv, condensed/righthand-0-2-condensed.csv]
    paper_frames: 957
  - name: '0-4'
    frames: 1508
    labels: {file: labels_test.csv, rows: [957, 2465]}
    poses:
      - {file: poses_test.bvh, rows: [957, 2465]}
    condensed: [condensed/lefthand-0-4-condensed.csv, condensed/righthand-0-4-condensed.csv]
  - name: '0-6'
    frames: 1364
    labels: {file: labels_test.csv, rows: [2465, 3829]}
    poses:
      - {file: poses_test.bvh, rows: [2465, 3829]}
    condensed: [condensed/lefthand-0-6-condensed.csv, condensed/righthand-0-6-condensed.csv]
  - name: '0-8'
    frames: 1283
    labels: {file: labels_test.csv, rows: [3829, 5112]}
    poses:
      - {file: poses_test.bvh, rows: [3829, 5112]}
    condensed: [condensed/lefthand-0-8-condensed.csv, condensed/righthand-0-8-condensed.csv]
  - name: '0-10'
    frames: 1635
    labels: {file: labels_test.csv, rows: [5112, 6747]}
    poses:
      - {file: poses_test.bvh, rows: [5112, 6747]}
    condensed: [condensed/lefthand-0-10-condensed.csv, condensed/righthand-0-10-condensed.csv]
  - name: '0-11'
    frames: 1810
    labels: {file: labels_test.csv, rows: [6747, 8557]}
    poses:
      - {file: poses_test.bvh, rows: [6747, 8557]}
    condensed: [condensed/lefthand-0-11-condensed.csv, condensed/righthand-0-11-condensed.csv]
    paper_frames: 1811
    subject: another person than the subject of 0-0 (no public file gives that person's bone offsets)
