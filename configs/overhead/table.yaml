# `robot overhead`: seed 003's overhead tracker for a fleet of identical micro cars on a 1.2 x 0.9 m
# table under a projector. Every key is documented in docs/readme/overhead.md.
camera:
  source: "0"          # camera index, video file or folder of images (--sim WORLD replaces it)
  fps: 30.0            # frame rate of a folder of images
table: {width: 1.2, depth: 0.9}
car: {length: 0.040, width: 0.022, max_speed: 0.3}
fleet: []              # names left to right when no controller sends them (--names a,b,c)
calibration:
  method: chessboard   # chessboard (projected by the controller), corners (clicked), homography (given)
  board: {squares_x: 10, squares_y: 7, square: 0.08, origin: [0.2, 0.17]}
tracker:
  threshold: 110       # seed 003: the lowest grey level at which no projection shows
  close: 7
link:
  zenoh: false         # --zenoh: calibration and identification requests from the controller, reports out
  prefix: overhead
  listen: ["tcp/127.0.0.1:7448"]
