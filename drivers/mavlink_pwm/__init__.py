"""MAVLink PWM motor board: a two-motor base driven through an ArduPilot Rover or a small MAVLink board.

`codec` frames and decodes MAVLink with pymavlink's generated dialect,
`mixer` turns (v, w) into pulse widths, `config` holds the config section and
`driver` the `DriveBase` implementation (imported lazily by `robot/assemble.py`'s driver table).
"""
