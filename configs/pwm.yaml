# Seed 002's platform: a home-built base whose motors a microcontroller drives by PWM
# (an ArduPilot Rover board set up for skid steering, over MAVLink), a USB webcam, and
# ultrasonic rangers; it follows a person by the colour of their shirt.
# On the robot: robot run configs/pwm.yaml
# In simulation (the real MAVLink driver against the fake board over a pty, the webcam
# rendered): robot run configs/pwm.yaml --set fake=true
name: pwm
description: PWM motor board over MAVLink with a webcam, HSV shirt colour (seed 002 used YUV), ultrasonic stop.
base:
  type: mavlink-pwm
  port: /dev/ttyACM0        # the board's USB port; or udpin:0.0.0.0:14550 for a telemetry radio
  baud: 115200
  mixing: board             # the Rover mixes throttle (RC3) and steering (RC1) for skid steering
  method: rc-override
  max_v: 0.6
  max_w: 2.0
  wheel_base: 0.3
  ranges:                   # DISTANCE_SENSOR ids of the ultrasonic rangers (seed 002)
    - {id: 0, angle_deg: 0, x: 0.2}
    - {id: 1, angle_deg: 30, x: 0.18, y: 0.1}
    - {id: 2, angle_deg: -30, x: 0.18, y: -0.1}
camera:
  type: opencv
  source: 0                 # /dev/video0
  width: 320
  height: 240
  fps: 30
  hfov_deg: 50
camera_mount:
  height: 0.9
  forward: 0.1
  tilt_deg: 0
pantilt:
  type: none
perception:
  type: tracking
  target:
    # Seed 002 segmented on U and V (space: yuv, centre [180.0, 109.7] +-14/10); U and V still scale
    # with the light. HSV's hue does not: in 40 drawn worlds (robot scenarios' distributions) the
    # YUV class found the visible shirt in 86 % of frames, this one in all of them.
    colours:
      - name: shirt
        space: hsv
        centre: [115.0, 210.0, 150.0]   # the blue shirt of worlds/person.yaml, [30, 60, 200] RGB
        lower: [5.0, 70.0, 120.0]
        upper: [5.0, 45.0, 105.0]
    min_area: 150
    # the webcam's auto white balance moves the shirt's hue when it fills the frame (115 -> 109 at
    # 0.45 m in a drawn world): the class's hue follows the followed shirt by up to 8 (vision.hue_follow)
    hue_follow: {max_drift: 8.0}
    # the shirt of an adult 1.5-1.9 m tall (0.47-0.82 of stature): a blob of its hue lying wholly below
    # (a box on the floor) or above this at its range, from camera_mount's height and tilt, is not followed
    height: [0.7, 1.6]
  filters: {median: 3, gaussian: 3}     # seed 002: median then Gaussian filtering
  tracker: kalman
  # Ranged by the shirt's width: unlike the area (seed 002's Table I, `type: table`, fitted
  # for 2-11 m), the width survives the shirt being cut by the top of the frame up close.
  distance: {type: size, size_m: 0.45, measure: width}
behaviour:
  type: follow
  distance: 1.2
  max_v: 0.5
  chase_reverse: 0.5         # back off a target coming at the robot up to 0.5 m/s; no rear ranger, so only along the body's own path of the last obstacle.retrace_time s (else max_reverse)
  # seed 002: a circular search path; turning 1.0 rad/s on it (0.2 m/s on a 0.2 m circle), as 0.375 rad/s
  # (0.15 m/s, 0.4 m) never caught up with a person walking round the robot at 0.6 m/s 1.2 m off
  search: {mode: circle, circle_speed: 0.2, circle_radius: 0.2}
  obstacle: {stop_distance: 0.4}
  speech:                   # seed 002's voice prompts, through espeak-ng where installed
    search: "Where are you?"
    follow: "Following you."
    wait_on_obstacle: "Something is in my way."
loop:
  rate: 20
sim:
  world: ../worlds/person.yaml
