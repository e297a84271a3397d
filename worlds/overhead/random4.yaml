# Four cars on random closed paths, each in its own quarter of the table (so they never overlap),
# under the default changing projection. Seeded: the same paths every run. Keys: docs/readme/overhead.md.
duration: 30.0
seed: 11
cars:
  - {name: a, colour: [235, 235, 230], path: {type: random, region: [0.08, 0.08, 0.56, 0.42], speed: 0.2, seed: 1}}
  - {name: b, colour: [30, 30, 32], path: {type: random, region: [0.64, 0.08, 1.12, 0.42], speed: 0.25, seed: 2}}
  - {name: c, colour: [200, 40, 40], path: {type: random, region: [0.08, 0.48, 0.56, 0.82], speed: 0.3, seed: 3}}
  - {name: d, colour: [40, 60, 200], path: {type: random, region: [0.64, 0.48, 1.12, 0.82], speed: 0.15, seed: 4}}
lighting:
  - {t: 0.0, level: 1.0}
  - {t: 15.0, level: 0.85}
