# Seed 004's simulated building: a corridor loop around a block of rooms, a room to the east through a door,
# five ceiling cameras whose views overlap in a ring (A-B-C-D-A) plus C-E (walls 2.5 m tall: no camera sees a
# robot behind one), two robots with distinct LED markers. Keys: docs/readme/network.md. Metres, x east, y north, radians CCW from +x.
seed: 4
width: 18.0
depth: 9.0
noise: 4.0
blocks:                                     # 2.5 m tall (the default): cameras do not see through them
  - {x0: 3.0, y0: 3.0, x1: 10.0, y1: 6.0}    # the rooms inside the loop
  - {x0: 13.0, y0: 0.0, x1: 13.2, y1: 4.0}   # wall to the east room, door from y 4.0 to 5.4
  - {x0: 13.0, y0: 5.4, x1: 13.2, y1: 9.0}
glossy:
  - {x0: 4.0, y0: 0.3, x1: 7.0, y1: 2.7}     # a polished stretch of the south corridor
cameras:
  - {name: A, x: 1.5, y: 1.5, z: 4.0, yaw: 1.5708, fov: 1.9}
  - {name: B, x: 8.0, y: 1.5, z: 4.0, yaw: 1.5708, fov: 1.9}
  - {name: C, x: 11.5, y: 6.0, z: 4.0, yaw: 0.0, fov: 1.9}
  - {name: D, x: 3.2, y: 7.5, z: 4.5, yaw: 1.5708, fov: 1.9}    # west and high: sees down the west corridor past the rooms' walls and still meets C
  - {name: E, x: 16.8, y: 4.5, z: 4.0, yaw: 0.0, fov: 1.9}
robots:
  - name: r1
    rows: [[R, R], [B, B]]
    waypoints: [[1.5, 1.5], [11.5, 1.5], [11.5, 7.5], [1.5, 7.5]]
    speed: 0.5
    strip_length: 0.3
    strip_width: 0.05
  - name: r2
    rows: [[B, R], [R, R]]
    # its own lane (0.9 m beside r1's), into the east room through the door and back
    waypoints: [[12.2, 6.6], [12.2, 4.7], [15.5, 4.7], [15.5, 7.5], [15.5, 1.5], [15.5, 4.7], [12.2, 4.7],
                [12.2, 2.4], [2.4, 2.4], [2.4, 6.6]]
    speed: 0.5
    strip_length: 0.3
    strip_width: 0.05
lights:
  - {colour: R, x: 2.0, y: 0.2, z: 2.0, length: 0.25, width: 0.25}              # a red lamp on the south wall
  - {colour: B, x: 9.0, y: 8.8, z: 1.5, length: 0.3, width: 0.3, blink: 0.5}     # a blue blinking lamp
  - {colour: R, x: 12.0, y: 8.8, z: 2.2, length: 0.3, width: 0.06, angle: 0.0}  # an exit sign: a red bar
  - {colour: R, x: 16.5, y: 8.0, z: 1.0, length: 0.3, width: 0.05, angle: 1.57, blink: 1.0}  # a blinking
  - {colour: B, x: 16.74, y: 8.0, z: 1.0, length: 0.3, width: 0.05, angle: 1.57, blink: 1.0} # red-blue pair
people:
  - {name: walker, waypoints: [[2.0, 2.2], [10.8, 2.2], [10.8, 7.0], [2.0, 7.0]], speed: 0.9, colour: [200, 40, 40]}
  - {name: visitor, waypoints: [[3.6, 8.2]], speed: 0.0, colour: [60, 90, 160], wave_from: 70.0, wave_until: 90.0}
