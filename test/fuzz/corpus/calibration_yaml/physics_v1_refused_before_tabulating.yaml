format_version: 1
model: physics
length_unit: ft
order: 0
rotation: rotvec
basis:
  type: monomial
  normalization:
    center: [0.0005312444081160272, 4.819657738855384, 0.5134946311762398]
    half_extent: [7.819422420726632, 6.3293489709219175, 9.436904990801718]
  exponents: [[0, 0, 0]]
coefficients:
  x: [0]
  y: [0]
  z: [1]
  wx: [0]
  wy: [1]
  wz: [0]
physics:
  transmitter_position: [0.06, 8.42, -2.32]
  transmitter_orientation: [1, 0, 0, 0]
  hemisphere: [0, -1, 0]
  dipoles:
    - {position: [4.986170489327322, 8.010431439525891674632, 2.939123746647725], polarisability: 10.949096460899252}
    - {position: [-8.062296653429084, 7.602557222304967, -2.87588973788087], polarisability: 9.831859033776691}
  planes:
    - {normal: [0, -1, 0], offset: -9.87705034626464, strength: 0.12807001635656004}
    - {normal: [0, -1, 0], offset: -0.10658546373062989, strength: 0.20742074302029806}
  grid_nodes: 28
  grid_extension: 0.5
  rms_residual: 0.052312528841851356
volume:
  min: [-3.9091799659551993, 1.654983253394426, -4.20495786422462]
  max: [1.910242454771432, 7.9843322243163435, 5.231947126577099]
  margin: 0
  max_position_correformat_version: 1
model: physics
length_unit: ft
order: 0
rotation: rotvecs
is(ba:
  type: mo716525, 0.981049203603¬4493, 0.46267786526446402, 8.174359676214118], [-0.132832835, 8.049261148788 stations)
