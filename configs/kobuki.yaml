# Seed 001's platform: a Kobuki base with an RGB-D camera (Intel RealSense) following a
# coloured target, ranging it from the aligned depth image.
# On the robot: robot run configs/kobuki.yaml
# In simulation (the real Kobuki driver against the byte-level fake over a pty, the RGB-D
# camera rendered): robot run configs/kobuki.yaml --set fake=true
name: kobuki
description: Kobuki base with an RGB-D camera, HSV colour target, distance from depth.
base:
  type: kobuki
  port: /dev/kobuki          # the udev rule from kobuki_ftdi; else /dev/ttyUSB0
  baud: 115200
  max_speed: 0.7
camera:
  type: realsense
  width: 424                 # a RealSense D4xx colour+depth mode that keeps a small computer up
  height: 240
  fps: 30
  depth: true
camera_mount:
  height: 0.35
  forward: 0.08
  tilt_deg: -15
pantilt:
  type: none
perception:
  type: tracking
  target:
    # HSV (OpenCV: H 0-180, S and V 0-255): light level and shading move V (and a little S), not H, so one
    # class holds from brightness 0.4 to 1.5 (in 40 drawn worlds, robot scenarios' distributions: the Lab
    # class found the visible ball in 56 % of frames, this one in 99 %); H +-5 (10 deg) keeps hues
    # 12 deg or more away out.
    colours:
      - name: ball
        space: hsv
        centre: [0.0, 210.0, 150.0]   # red wraps: H 175-180 and 0-5
        lower: [5.0, 70.0, 120.0]
        upper: [5.0, 45.0, 105.0]
    min_area: 40
    shape: round
  tracker: kalman
  distance: {type: depth, offset: 0.1}   # depth sees the near surface; + the 0.2 m ball's radius
behaviour:
  type: follow
  distance: 1.0
  max_v: 0.35                # seed 001 used 0.2 m/s; the default world's ball moves at 0.3
  chase_reverse: 0.5         # back off a target coming at the robot up to 0.5 m/s; no rear ranger, so only along the body's own path of the last obstacle.retrace_time s (else max_reverse)
  # seed 001 searched by rotating at 0.62 rad/s; a ball rolling round the robot at the base's 0.7 m/s a metre
  # off moves 0.7 rad/s round it, which that turn never catches up with (random world 2 of --seed 1: 15 s
  # turning after it): the search turns at the body's max_w instead, 1.5 times faster than such a target
  search: {mode: rotate, rate: 1.2}
loop:
  rate: 20
sim:
  world: ../worlds/default.yaml
