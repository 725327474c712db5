generator:
  commit: fc1a1e5836ca1e4f6222d04b71a4aacb4456d350
sensor: vlp16
sequences:
  '00':
    trajectory: 00.txt
    start: 0
    frames: 1200
    scene: urban
    seed: 0
  '01':
    trajectory: 01.txt
    start: 0
    frames: 1100
    scene: urban
    seed: 1
  '02':
    trajectory: 02.txt
    start: 0
    frames: 1200
    scene: urban
    seed: 2
  '03':
    trajectory: 03.txt
    start: 0
    frames: 800
    scene: urban
    seed: 3
  '04':
    trajectory: 04.txt
    start: 0
    frames: 270
    scene: urban
    seed: 4
  '05':
    trajectory: 05.txt
    start: 0
    frames: 1200
    scene: urban
    seed: 5
  '06':
    trajectory: 06.txt
    start: 0
    frames: 1100
    scene: urban
    seed: 6
  '07':
    trajectory: 07.txt
    start: 0
    frames: 1100
    scene: urban
    seed: 7
  08:
    trajectory: 08.txt
    start: 0
    frames: 1200
    scene: urban
    seed: 8
  09:
    trajectory: 09.txt
    start: 0
    frames: 1200
    scene: urban
    seed: 9
  '10':
    trajectory: 10.txt
    start: 0
    frames: 1200
    scene: urban
    seed: 10
train:
- '00'
- '01'
- '02'
- '03'
- '04'
- '05'
test:
- '06'
- '07'
- 08
- 09
- '10'
arms:
  tuned:
    copies: 0
    trials: 64
seed: 0
n_startup_trials: 8
pruner:
  type: none
space:
  mapping.voxel_size:
    type: float
    low: 0.5
    high: 2.0
  adaptive_threshold.initial_threshold:
    type: float
    low: 0.5
    high: 4.0
    log: true
  mapping.max_points_per_voxel:
    type: int
    low: 5
    high: 40
  data.deskew:
    type: bool
fixed:
  data.max_range: 100.0
lengths:
- 100
- 200
- 300
- 400
- 500
- 600
- 700
- 800
aggregate: mean
scan_timeout_s: 10.0
