# Seed 000's platform: a Pioneer 2-DX (P2OS) with a Sony EVI-D30 pan-tilt-zoom camera and
# a 160x120 frame grabber; the head tracks the target and the body turns to bring the head
# back to centre.
# On the robot: robot run configs/pioneer.yaml
# Against MobileSim/AMRISim (their default robot is a P3-DX, so set its parameters, or the base drives
# about 58 % of the distance asked):
#   robot run configs/pioneer.yaml --set base.port=socket://127.0.0.1:8101 --set base.model=p3dx \
#       --set camera.fake=true --set pantilt.fake=true
# In simulation (the real P2OS and VISCA drivers against their byte-level fakes over ptys,
# the camera rendered): robot run configs/pioneer.yaml --set fake=true
name: pioneer
description: Pioneer 2-DX with a Sony EVI-D30 PTZ camera, HSV colour target (seed 000 used RGB).
base:
  type: p2os
  port: /dev/ttyS0          # the controller's HOST serial port (a USB adapter: /dev/ttyUSB0)
  baud: 9600
  model: p2dx               # the seed's robot; it wins over what the robot says (the driver and robot check warn on a mismatch): against MobileSim/AMRISim's default P3-DX use --set base.model=p3dx
  max_speed: 0.5
  sonar: true
camera:
  type: opencv
  source: 0                 # the frame grabber (/dev/video0)
  width: 160                # seed 000 worked on 160x120 images
  height: 120
  fps: 30
  hfov_deg: 48.8            # EVI-D30 at the wide end
camera_mount:
  height: 0.45
  forward: 0.1
  tilt_deg: 0               # the PTZ head does the tilting
pantilt:
  type: visca
  port: /dev/ttyUSB1        # the camera's VISCA RS-232 (8-pin mini-DIN to DB-9)
  model: EVI-D30
  baud: 9600
perception:
  type: tracking
  target:
    # Seed 000 thresholded R, G, B (space: rgb, a centre and two tolerances per channel); the same
    # centre-and-tolerances class in HSV holds across light levels, which RGB thresholds do not
    # (brightness scales every RGB channel). H +-5 (10 deg) keeps hues 12 deg or more away out.
    colours:
      - name: ball
        space: hsv
        centre: [0.0, 210.0, 150.0]   # red wraps: H 175-180 and 0-5
        lower: [5.0, 70.0, 120.0]
        upper: [5.0, 45.0, 105.0]
    min_area: 6
    shape: round
  tracker: kalman
  distance: {type: size, size_m: 0.2, measure: diameter}
behaviour:
  type: follow
  distance: 1.0
  max_v: 0.3
  chase_reverse: 0.5         # back off a target that comes at the robot (a path folding back) up to 0.5 m/s
  search: {mode: sweep, sweep_range_deg: 90, sweep_rate_deg: 60}   # seed 000: sweep the head first, then turn the body
  # Seed 000's head gains are P 0.26, I 0.2, D 0.2 (the code's defaults). With this loop's
  # delays (a camera frame, a tick, and a tick for the command to reach the head) that I gain
  # leaves the head loop unstable (robot tune); these keep the seed's D, trim P and I, and
  # give over 45 degrees of phase margin. The filter and limit are the ones these gains were
  # measured with (a section given in part now keeps the seed's 0.0 and 0.5 for the keys left out).
  pan: {kp: 0.2, ki: 0.01, kd: 0.2, derivative_filter: 0.05, integral_limit: 1.0}
  tilt: {kp: 0.2, ki: 0.01, kd: 0.2, derivative_filter: 0.05, integral_limit: 1.0}
  head_return_gain: 1.5
loop:
  rate: 20
sim:
  world: ../worlds/default.yaml
