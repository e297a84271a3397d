# Seven identical micro cars (one black, one white, the rest coloured) on the 1.2 x 0.9 m table under a
# changing projected scene: loops, touching pairs, a near-miss crossing, stops, a hand passing over a car
# and room-light changes. The benchmark's main world (bench/bench_overhead.py). Keys: docs/readme/overhead.md.
duration: 40.0
seed: 3
camera: {mount_height: 1.3, hfov: 60.0, offset: [0.03, -0.02], tilt: 3.0, roll: -2.0, yaw: 4.0, noise: 2.0}
projector: {roads: true, colour_fields: 5, pedestrians: 8, change_every: 4.0}
car: {length: 0.040, width: 0.022}
lighting:
  - {t: 0.0, level: 1.0}
  - {t: 10.0, level: 1.0}
  - {t: 14.0, level: 0.8}
  - {t: 22.0, level: 0.8}
  - {t: 26.0, level: 1.25}
  - {t: 34.0, level: 1.25}
  - {t: 38.0, level: 1.0}
cars:
  # a white and a black car on lanes one car width apart: the black one overtakes, touching, every ~16 s
  - {name: white, colour: [235, 235, 230], path: {type: loop, centre: [0.3, 0.3], radii: [0.18, 0.15], speed: 0.2}}
  - {name: black, colour: [30, 30, 32], path: {type: loop, centre: [0.3, 0.3], radii: [0.202, 0.172], speed: 0.3,
     phase: 3.1416, stops: [[30.0, 33.0]]}}
  # nose to tail on one loop, touching (one car length apart along the path), top speed
  - {name: red, colour: [200, 40, 40], path: {type: loop, centre: [0.85, 0.3], radii: [0.2, 0.16], speed: 0.3, phase: -1.5708}}
  - {name: green, colour: [40, 180, 60], path: {type: loop, centre: [0.85, 0.3], radii: [0.2, 0.16], speed: 0.3,
     phase: -1.36}}
  # opposite directions on lanes one car width apart: they brush past each other twice a lap
  - {name: blue, colour: [40, 60, 200], path: {type: waypoints, points: [[0.15, 0.66], [1.05, 0.66], [1.05, 0.8], [0.15, 0.8]],
     loop: true, speed: 0.25}}
  - {name: yellow, colour: [220, 200, 40], path: {type: waypoints, points: [[1.05, 0.682], [0.15, 0.682], [0.15, 0.56], [1.05, 0.56]],
     loop: true, speed: 0.25, stops: [[5.0, 8.0], [18.0, 20.0]]}}
  # a car that stands, then turns on the spot (every orientation), under the hand
  - {name: orange, colour: [230, 120, 30], path: {type: still, x: 0.6, y: 0.47, heading: 0.5, spin: 0.4}}
hands:
  - {start: 12.0, duration: 2.0, start_at: [0.45, 0.6], end_at: [0.75, 0.35], hold: 0.6}
  - {start: 24.0, duration: 1.6, start_at: [0.9, 0.55], end_at: [0.9, 0.2], hold: 0.3}
