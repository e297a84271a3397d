# The default simulated robot: a differential-drive base in a simulated room,
# a rendered 320x240 camera, following the red ball of worlds/default.yaml.
name: sim
description: Simulated differential-drive robot with a fixed colour camera.
base:
  type: sim
  max_v: 0.6
  max_w: 2.0
  max_accel: 0.8
  max_angular_accel: 3.0
  ranges:
    - {angle_deg: 0, x: 0.2, y: 0.0, max_range: 3.0}
    - {angle_deg: 30, x: 0.18, y: 0.1, max_range: 3.0}
    - {angle_deg: -30, x: 0.18, y: -0.1, max_range: 3.0}
    - {angle_deg: 180, x: -0.2, y: 0.0, max_range: 3.0}   # rear: lets the follower back off fast (chase_reverse)
camera:
  type: sim
  width: 320
  height: 240
  fps: 30
  hfov_deg: 60
camera_mount:
  height: 0.4
  forward: 0.1
  tilt_deg: -15
pantilt:
  type: none
perception:
  type: tracking
  target:
    # HSV (OpenCV: H 0-180, S and V 0-255): light level and shading move V (and a little S), not H, so one
    # class holds from brightness 0.4 to 1.5 (in 40 drawn worlds, robot scenarios' distributions: the Lab
    # class found the visible ball in 59 % of frames, this one in 99 %); H +-5 (10 deg) keeps hues
    # 12 deg or more away out.
    colours:
      - name: ball
        space: hsv
        centre: [0.0, 210.0, 150.0]   # red wraps: H 175-180 and 0-5
        lower: [5.0, 70.0, 120.0]
        upper: [5.0, 45.0, 105.0]
    min_area: 12
    shape: round
  tracker: kalman
  distance: {type: size, size_m: 0.2, measure: diameter}   # max(w, h): robust when the ball is cut by the frame edge
behaviour:
  type: follow
  distance: 1.0
  max_v: 0.3
  chase_reverse: 0.5         # back off a target that comes at the robot (a path folding back) up to 0.5 m/s
loop:
  rate: 20
sim:
  world: ../worlds/default.yaml
  seed: 0
