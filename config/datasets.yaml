# Dataset entries (embedded by the workflow config under `datasets:`).
# Schema of one entry: workflow/schemas/dataset.schema.yaml; code: medirl.data.config.
# A new delimited-text dataset is one more entry here (files + checksums, columns,
# unit, time step, splits): no code change.
datasets:
  eth_ucy:
    description: >-
      ETH (Pellegrini et al., ICCV 2009) and UCY (Lerner et al., Eurographics 2007)
      in the Social-GAN leave-one-scene-out split (Gupta et al., CVPR 2018), as shipped
      by Trajectron++ (MIT) at commit 1031c7bd.
    root: eth_ucy_sgan_split
    files:
      - path: LICENSE_Trajectron-plus-plus_MIT.txt
        url: https://raw.githubusercontent.com/StanfordASL/Trajectron-plus-plus/1031c7bd1a444273af378c1ec1dcca907ba59830/LICENSE
        sha256: 4fae59f3f316205676490385a76470d7420f8162304306a32d1e668a2f1c3680
      - path: all_data/biwi_eth.txt
        url: https://raw.githubusercontent.com/StanfordASL/Trajectron-plus-plus/1031c7bd1a444273af378c1ec1dcca907ba59830/experiments/pedestrians/raw/raw/all_data/biwi_eth.txt
        sha256: cf8d3fd342a15f409ebc2a1fc76b91a0f06390bd21f1e11410f3859331ab082b
      - path: train/biwi_eth_train.txt
        url: https://raw.githubusercontent.com/StanfordASL/Trajectron-plus-plus/1031c7bd1a444273af378c1ec1dcca907ba59830/experiments/pedestrians/raw/raw/train/biwi_eth_train.txt
        sha256: 7905d1337f8466c3ebcd80e8264158209370e939774a371d215491256128407e
      - path: val/biwi_eth_val.txt
        url: https://raw.githubusercontent.com/StanfordASL/Trajectron-plus-plus/1031c7bd1a444273af378c1ec1dcca907ba59830/experiments/pedestrians/raw/raw/val/biwi_eth_val.txt
        sha256: ed19f8ee52e024788658d70060c1452b991aa506b78ea649c74f79e075ad20b9
      - path: all_data/biwi_hotel.txt
        url: https://raw.githubusercontent.com/StanfordASL/Trajectron-plus-plus/1031c7bd1a444273af378c1ec1dcca907ba59830/experiments/pedestrians/raw/raw/all_data/biwi_hotel.txt
        sha256: 9caa771bb9153d6b809dd0916b6f86761b641e6bbb15e766c1de3133fbbb7fcf
      - path: train/biwi_hotel_train.txt
        url: https://raw.githubusercontent.com/StanfordASL/Trajectron-plus-plus/1031c7bd1a444273af378c1ec1dcca907ba59830/experiments/pedestrians/raw/raw/train/biwi_hotel_train.txt
        sha256: f3f485043273e3d972efd73770df0021ec7d3d5135f60d2e2ca5809f68d6f104
      - path: val/biwi_hotel_val.txt
        url: https://raw.githubusercontent.com/StanfordASL/Trajectron-plus-plus/1031c7bd1a444273af378c1ec1dcca907ba59830/experiments/pedestrians/raw/raw/val/biwi_hotel_val.txt
        sha256: 5c6026c5c6feb81295187e2e063d86197344428811ac2ae98a45bdfb5dfa79ed
      - path: all_data/crowds_zara01.txt
        url: https://raw.githubusercontent.com/StanfordASL/Trajectron-plus-plus/1031c7bd1a444273af378c1ec1dcca907ba59830/experiments/pedestrians/raw/raw/all_data/crowds_zara01.txt
        sha256: 1147a1962a09abfb86f28c6cddcac862e095a0cf129b3016385b69eacdd09d85
      - path: train/crowds_zara01_train.txt
        url: https://raw.githubusercontent.com/StanfordASL/Trajectron-plus-plus/1031c7bd1a444273af378c1ec1dcca907ba59830/experiments/pedestrians/raw/raw/train/crowds_zara01_train.txt
        sha256: 5b2ff1a334f4b3e8595e0ee898874b1795561db7bde97e90cbc4a1382c8c3d56
      - path: val/crowds_zara01_val.txt
        url: https://raw.githubusercontent.com/StanfordASL/Trajectron-plus-plus/1031c7bd1a444273af378c1ec1dcca907ba59830/experiments/pedestrians/raw/raw/val/crowds_zara01_val.txt
        sha256: d5212e4e3289aa44365e5ce34a476ef2a4208c89bd6a29204ece097c7f33c157
      - path: all_data/crowds_zara02.txt
        url: https://raw.githubusercontent.com/StanfordASL/Trajectron-plus-plus/1031c7bd1a444273af378c1ec1dcca907ba59830/experiments/pedestrians/raw/raw/all_data/crowds_zara02.txt
        sha256: 8a649d0f8c9ae75c87c4d23a85f892786b0aa30266e996c7be03e69dafff22ff
      - path: train/crowds_zara02_train.txt
        url: https://raw.githubusercontent.com/StanfordASL/Trajectron-plus-plus/1031c7bd1a444273af378c1ec1dcca907ba59830/experiments/pedestrians/raw/raw/train/crowds_zara02_train.txt
        sha256: 9fd606341135d7d211c3af259c9eb2c25e4c7035efc43d3007ceeef6f954b247
      - path: val/crowds_zara02_val.txt
        url: https://raw.githubusercontent.com/StanfordASL/Trajectron-plus-plus/1031c7bd1a444273af378c1ec1dcca907ba59830/experiments/pedestrians/raw/raw/val/crowds_zara02_val.txt
        sha256: 361949e5655814680e1185bdd23344932f7b6ccc0d7120c34b523495d0fc69f8
      - path: all_data/crowds_zara03.txt
        url: https://raw.githubusercontent.com/StanfordASL/Trajectron-plus-plus/1031c7bd1a444273af378c1ec1dcca907ba59830/experiments/pedestrians/raw/raw/all_data/crowds_zara03.txt
        sha256: 16b3e899932c4baacd07f45013d5b921f90bc5a29eb2b0fe42f4d7c904ac3108
      - path: train/crowds_zara03_train.txt
        url: https://raw.githubusercontent.com/StanfordASL/Trajectron-plus-plus/1031c7bd1a444273af378c1ec1dcca907ba59830/experiments/pedestrians/raw/raw/train/crowds_zara03_train.txt
        sha256: d38a0a6cd1e24adadbb3b15cac97b747e5c6ace2c59d457d805f38a4d91d5a03
      - path: val/crowds_zara03_val.txt
        url: https://raw.githubusercontent.com/StanfordASL/Trajectron-plus-plus/1031c7bd1a444273af378c1ec1dcca907ba59830/experiments/pedestrians/raw/raw/val/crowds_zara03_val.txt
        sha256: 60d464e21fd3851fab146ec3b35d0db4155b3c057f4b46050336eac59314f0f5
      - path: all_data/students001.txt
        url: https://raw.githubusercontent.com/StanfordASL/Trajectron-plus-plus/1031c7bd1a444273af378c1ec1dcca907ba59830/experiments/pedestrians/raw/raw/all_data/students001.txt
        sha256: a6d87f278d94136fe39b8be91555487a29ac77259ae403b9dba2d5c18caf7b5b
      - path: train/students001_train.txt
        url: https://raw.githubusercontent.com/StanfordASL/Trajectron-plus-plus/1031c7bd1a444273af378c1ec1dcca907ba59830/experiments/pedestrians/raw/raw/train/students001_train.txt
        sha256: f41a0a63301e1c15104205c4a1540db477ddc3330ee2801a976d7b9fc238a63e
      - path: val/students001_val.txt
        url: https://raw.githubusercontent.com/StanfordASL/Trajectron-plus-plus/1031c7bd1a444273af378c1ec1dcca907ba59830/experiments/pedestrians/raw/raw/val/students001_val.txt
        sha256: dc8f3147820e80642903041b017292eb03ea5df81ffd2974b47a725d8ffeb394
      - path: all_data/students003.txt
        url: https://raw.githubusercontent.com/StanfordASL/Trajectron-plus-plus/1031c7bd1a444273af378c1ec1dcca907ba59830/experiments/pedestrians/raw/raw/all_data/students003.txt
        sha256: e25798b660634330aa89f8bb259425de720e84d0873902726c1d1f4ccff21d6c
      - path: train/students003_train.txt
        url: https://raw.githubusercontent.com/StanfordASL/Trajectron-plus-plus/1031c7bd1a444273af378c1ec1dcca907ba59830/experiments/pedestrians/raw/raw/train/students003_train.txt
        sha256: 85fe6324e9a0b94acb21617eb0331f543fe5ebf0caee1e253794bca554f35daf
      - path: val/students003_val.txt
        url: https://raw.githubusercontent.com/StanfordASL/Trajectron-plus-plus/1031c7bd1a444273af378c1ec1dcca907ba59830/experiments/pedestrians/raw/raw/val/students003_val.txt
        sha256: b7aa6dcedba0e9036272dc363e2a25e6bb80d7485d75dcb3fff918ce01b10e24
      - path: all_data/uni_examples.txt
        url: https://raw.githubusercontent.com/StanfordASL/Trajectron-plus-plus/1031c7bd1a444273af378c1ec1dcca907ba59830/experiments/pedestrians/raw/raw/all_data/uni_examples.txt
        sha256: 61f432c0ab3070ed0ef150fbeabcd7baf839cab5495a46e6105bd747f0a092a7
      - path: train/uni_examples_train.txt
        url: https://raw.githubusercontent.com/StanfordASL/Trajectron-plus-plus/1031c7bd1a444273af378c1ec1dcca907ba59830/experiments/pedestrians/raw/raw/train/uni_examples_train.txt
        sha256: 06866bea5c2f589094473371e9fb6b653c7af95e5f748434bc1024544c5e1c7a
      - path: val/uni_examples_val.txt
        url: https://raw.githubusercontent.com/StanfordASL/Trajectron-plus-plus/1031c7bd1a444273af378c1ec1dcca907ba59830/experiments/pedestrians/raw/raw/val/uni_examples_val.txt
        sha256: 436dfa865ffab37957e928e227a1b6cc836ab0e6b7652abbf5d06cdf5638dee4
    scenes: [biwi_eth, biwi_hotel, crowds_zara01, crowds_zara02, crowds_zara03, students001, students003, uni_examples]
    parts:
      all: all_data/{scene}.txt
      train: train/{scene}_train.txt
      val: val/{scene}_val.txt
    format:
      delimiter: "\t"
      header: false
      columns: {frame: 0, id: 1, x: 2, y: 3}
      frame_dt: 0.04        # frame numbers advance by 10 per 0.4 s sample
      unit: m
      native_dt: 0.4
      target_dt: 0.4
      max_speed: 10.0
    windowing: sliding      # Social-GAN rule: 20 consecutive frames of each file's frame list
    min_peds: 1             # a sequence counts when more than one pedestrian is present in all 20
    neighbours: same_time
    # Validation from each training scene's val/ file. A dataset whose scenes have one
    # file each carves it from the training scenes by track instead:
    #   {kind: leave_out, test_scenes: [...], train_part: all, val_fraction: 0.2, val_seed: 0}
    splits:
      eth: {kind: leave_out, test_scenes: [biwi_eth]}
      hotel: {kind: leave_out, test_scenes: [biwi_hotel]}
      univ: {kind: leave_out, test_scenes: [students001, students003]}
      zara1: {kind: leave_out, test_scenes: [crowds_zara01]}
      zara2: {kind: leave_out, test_scenes: [crowds_zara02]}
      # Leave-one-scene-out validation (config/tune.yaml): the same test scenes, and one more
      # benchmark scene held out of training whose val/ file (the frames the benchmark splits
      # validate on, so no frame is used that they do not use) is the validation set: a setting
      # is judged on a scene the net never saw, as the test is. The held-out scene is the next
      # benchmark scene in the fixed order eth, hotel, univ, zara1, zara2, eth, so each validates
      # once; the nets trained on these splits are for choosing settings only.
      eth_loso: {kind: leave_out, test_scenes: [biwi_eth], val_scenes: [biwi_hotel]}
      hotel_loso: {kind: leave_out, test_scenes: [biwi_hotel], val_scenes: [students001, students003]}
      univ_loso: {kind: leave_out, test_scenes: [students001, students003], val_scenes: [crowds_zara01]}
      zara1_loso: {kind: leave_out, test_scenes: [crowds_zara01], val_scenes: [crowds_zara02]}
      zara2_loso: {kind: leave_out, test_scenes: [crowds_zara02], val_scenes: [biwi_eth]}
    # Walkable-area masks and homographies of the five benchmark scenes (scene channels,
    # medirl.scene), fetched and verified like the trajectories. Masks: Neural Social
    # Physics (BSD-2-style notice of the University of Leeds, kept in masks/README);
    # homographies and reference frames: OpenTraj (MIT) and TrajCoordAE.
    scene_context:
      root: eth_ucy_scenes
      files:
        - path: masks/README_Neural-Social-Physics.md
          url: https://raw.githubusercontent.com/realcrane/Human-Trajectory-Prediction-via-Neural-Social-Physics/8e94386dd47af3ea63d36944380d6574d4d8a147/README.md
          sha256: 4c96d310900c00f19f995521b65f3b55ff03ed85615d2f22319539e4b8931c40
        - path: masks/eth.png
          url: https://raw.githubusercontent.com/realcrane/Human-Trajectory-Prediction-via-Neural-Social-Physics/8e94386dd47af3ea63d36944380d6574d4d8a147/data/ETH/eth/oracle.png
          sha256: b9f19289e6c2ad9180ca082dd53a6589ece8c7d5ce3d162accdaaa12a43035a9
        - path: masks/hotel.png
          url: https://raw.githubusercontent.com/realcrane/Human-Trajectory-Prediction-via-Neural-Social-Physics/8e94386dd47af3ea63d36944380d6574d4d8a147/data/ETH/hotel/oracle.png
          sha256: ffc48bbbff1a1ead1e4bb050b15e365b163fe111362d9236ec67184b15dbdada
        - path: masks/univ.png
          url: https://raw.githubusercontent.com/realcrane/Human-Trajectory-Prediction-via-Neural-Social-Physics/8e94386dd47af3ea63d36944380d6574d4d8a147/data/UCY/univ/oracle.png
          sha256: 30b76b164ae3c00e3a90948230e2df7aea97a27783580adb5163c8c230e6dc5e
        - path: masks/zara1.png
          url: https://raw.githubusercontent.com/realcrane/Human-Trajectory-Prediction-via-Neural-Social-Physics/8e94386dd47af3ea63d36944380d6574d4d8a147/data/UCY/zara1/oracle.png
          sha256: 2b69405f54e858efb6558190b7c1571eb848ff7be2b9bba9eadf2d5f24701c72
        - path: masks/zara2.png
          url: https://raw.githubusercontent.com/realcrane/Human-Trajectory-Prediction-via-Neural-Social-Physics/8e94386dd47af3ea63d36944380d6574d4d8a147/data/UCY/zara2/oracle.png
          sha256: 40c0103f40ea5e2240b51da08c5f1077e6ecc5477103f95fa2f776b1a28822fa
        - path: homography/eth.txt
          url: https://raw.githubusercontent.com/crowdbotp/OpenTraj/97ec1d5e1b579f26febeaa9083705952deac338a/datasets/ETH/seq_eth/H.txt
          sha256: b6b116c0e1ff9d2b26019d7a43341d6f2518163f6c74545f55a10fd66d523020
        - path: homography/hotel.txt
          url: https://raw.githubusercontent.com/crowdbotp/OpenTraj/97ec1d5e1b579f26febeaa9083705952deac338a/datasets/ETH/seq_hotel/H.txt
          sha256: b62940ea5f69c89990673f91f88724937ed41387a39d8d68ad5bbc6d5ee5c8b7
        - path: homography/zara1.txt
          url: https://raw.githubusercontent.com/ycchen218/TrajCoordAE/a47abffa5247a255535dd309629c2a33410ff4a2/data/eth_ucy/zara1_H.txt
          sha256: e7d80505e070739d0ddca640fefd88e983373d11321f2621066c364efdd03a7c
        - path: homography/zara2.txt
          url: https://raw.githubusercontent.com/ycchen218/TrajCoordAE/a47abffa5247a255535dd309629c2a33410ff4a2/data/eth_ucy/zara2_H.txt
          sha256: 09be19bdec31149c78ae0a78ad290c00cd796b3047a65d02e9697dea45b2ac41
        - path: homography/univ.txt
          url: https://raw.githubusercontent.com/ycchen218/TrajCoordAE/a47abffa5247a255535dd309629c2a33410ff4a2/data/eth_ucy/students003_H.txt
          sha256: 9fa453ae62d0b3b5e84fb147004c78f3219a9f201ed62acc46c99b7c00fd09b8
        - path: reference/LICENSE_OpenTraj.txt
          url: https://raw.githubusercontent.com/crowdbotp/OpenTraj/97ec1d5e1b579f26febeaa9083705952deac338a/LICENSE
          sha256: 58b818c2b9857b7409b2ae049ed44fc08a9dca1c27409f20f515da3f16265dea
        - path: reference/eth.png
          url: https://raw.githubusercontent.com/crowdbotp/OpenTraj/97ec1d5e1b579f26febeaa9083705952deac338a/datasets/ETH/seq_eth/reference.png
          sha256: e668dd532dfb77acc49699fac2cbe13bd6ac8f97b27bbad3a21e137a9f3327d5
        - path: reference/hotel.png
          url: https://raw.githubusercontent.com/crowdbotp/OpenTraj/97ec1d5e1b579f26febeaa9083705952deac338a/datasets/ETH/seq_hotel/reference.png
          sha256: 4ba7e0b4616dd6a8d7afdafd1b7e73bc4958a45696a6aa475f789d042d733684
        - path: reference/univ.png
          url: https://raw.githubusercontent.com/crowdbotp/OpenTraj/97ec1d5e1b579f26febeaa9083705952deac338a/datasets/UCY/students03/reference.png
          sha256: 53986e97a375d2d51531f2efe3c3d275fd60a44624698b2e6fe0cdc24e61f99f
        - path: reference/zara1.png
          url: https://raw.githubusercontent.com/crowdbotp/OpenTraj/97ec1d5e1b579f26febeaa9083705952deac338a/datasets/UCY/zara01/reference.png
          sha256: 072154f4b57dde61c59c42019fd199380622b520e9824cb5b6566587a27b9394
        - path: reference/zara2.png
          url: https://raw.githubusercontent.com/crowdbotp/OpenTraj/97ec1d5e1b579f26febeaa9083705952deac338a/datasets/UCY/zara02/reference.png
          sha256: 4da7849a82acc40f0c288b903054d020735c14ce720c36c2c26bc2a4ef1f41c5
      maps:
        eth: {mask: masks/eth.png, homography: homography/eth.txt, pixel_order: row_col, reference: reference/eth.png}
        hotel: {mask: masks/hotel.png, homography: homography/hotel.txt, pixel_order: row_col, reference: reference/hotel.png}
        univ: {mask: masks/univ.png, homography: homography/univ.txt, pixel_order: col_row, reference: reference/univ.png}
        zara1: {mask: masks/zara1.png, homography: homography/zara1.txt, pixel_order: col_row, reference: reference/zara1.png}
        zara2: {mask: masks/zara2.png, homography: homography/zara2.txt, pixel_order: col_row, reference: reference/zara2.png}
      scene_of:  # SGAN file -> map (shared/data/README: zara03 lands 0.989 on zara2's mask; uni_examples is another view)
        biwi_eth: eth
        biwi_hotel: hotel
        students001: univ
        students003: univ
        crowds_zara01: zara1
        crowds_zara02: zara2
        crowds_zara03: zara2
        uni_examples: null
  thor_magni:
    description: >-
      THÖR-MAGNI Scenario 5 (Schreiter et al., IJRR 2024, doi:10.1177/02783649241274794),
      LHMP challenge extras (MIT) at commit 366aea8e; 502 tracklets of 20 samples at 0.4 s,
      z = motion-capture helmet height.
    root: thor_magni
    files:
      - path: Scenario_5.csv
        url: https://raw.githubusercontent.com/tmralmeida/lhmp-thor-magni-challenge-extras/366aea8ebc012d26c7d3b35cf5f5345c520022a0/data/Scenario_5.csv
        sha256: 670e86afe65cbef0379cdc09df0175b9d8886effcd785c8532274fe5d463922f
      - path: goals_positions.csv
        url: https://raw.githubusercontent.com/tmralmeida/lhmp-thor-magni-challenge-extras/366aea8ebc012d26c7d3b35cf5f5345c520022a0/data/goals_positions.csv
        sha256: 4d9ad52b2cd6989697e53a584a45e6a6b9b0b1add14f417a0a7ea0508b5aac73
      - path: maps_offsets.json
        url: https://raw.githubusercontent.com/tmralmeida/lhmp-thor-magni-challenge-extras/366aea8ebc012d26c7d3b35cf5f5345c520022a0/data/maps/offsets.json
        sha256: 92f00efc0d70ccb021446c6621d15aa942ada1230c51cbef02693102ef4715d7
      - path: README_lhmp-thor-magni-challenge-extras.md
        url: https://raw.githubusercontent.com/tmralmeida/lhmp-thor-magni-challenge-extras/366aea8ebc012d26c7d3b35cf5f5345c520022a0/README.md
        sha256: f476b6d588e84eb895ff560c18f6bf099a1672b98fb31092f6a5c04b72ef9ab8
      - path: LICENSE_repo_MIT.txt
        url: https://raw.githubusercontent.com/tmralmeida/lhmp-thor-magni-challenge-extras/366aea8ebc012d26c7d3b35cf5f5345c520022a0/LICENSE
        sha256: b744390b861a3d8849050f757338367d0104a021acdcd65bc8a3a583dc2085bf
    scenes: [Scenario_5]
    parts:
      all: "{scene}.csv"
    format:
      delimiter: ","
      header: true
      columns: {time: Time, id: tracklet_id, x: x, y: y, z: z, agent: ag_id}
      unit: m
      native_dt: 0.4
      target_dt: 0.4
      max_speed: 10.0
    windowing: tracklet     # one window per tracklet: first 8 observed, last 12 future
    neighbours: thor_recordings   # other helmets of the same recording at the same Time
    splits:
      scenario5: {kind: random, part: all, test_fraction: 0.3, val_fraction: 0.1, seed: 20240}
