"""What the fake camera needs to know about each Sony EVI model, taken from the protocol sheet.

Written from /work/shared/docs/protocols/visca.md independently of the
driver's tables (design.md: a fake that shares the driver's numbers would
hide the driver's mistakes). Sections cited are the sheet's.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class FakeModel:
    name: str
    vendor_id: int            # section 4: 0001 for EVI cameras
    model_id: int             # section 4
    pan_range: tuple[int, int]    # native units, section 6
    tilt_range: tuple[int, int]
    pan_per_deg: float        # section 6
    tilt_per_deg: float
    pan_table: tuple[float, ...]   # deg/s for speed bytes 1..N, section 7
    tilt_table: tuple[float, ...]
    zoom_max: int             # optical tele, section 8
    zoom_speeds: tuple[int, int]   # variable zoom p range, section 8
    focus_range: tuple[int, int] = (0x1000, 0x8400)  # far .. near, section 8
    rom: int = 0x0100         # any value (section 10)
    # What the camera-setting inquiries report at power-up (reply layouts: libvisca VISCA_get_*). Modes
    # are the factory defaults (WB auto 00, AE full auto 00, the on/off settings off, keylock off 00);
    # the iris, gain and shutter positions are what full-auto exposure happens to use, which depends on
    # the scene: the fake picks a mid-range value of each (UNCONFIRMED against a real camera).
    settings: tuple[tuple[str, int], ...] = (
        ("id", 0x0000), ("wb_mode", 0x00), ("ae_mode", 0x00), ("iris", 0x0B), ("gain", 0x01),
        ("shutter", 0x07), ("memory", 0x00), ("keylock", 0x00), ("backlight", 0x03), ("datascreen", 0x03),
        ("digital_zoom", 0x03))

    @property
    def max_pan_byte(self) -> int:
        return len(self.pan_table)

    @property
    def max_tilt_byte(self) -> int:
        return len(self.tilt_table)


# Section 7, EVI-D100 column: 01..18 deg/s.
_D100_TABLE = (2.0, 2.4, 3.0, 3.7, 4.7, 6.1, 7.4, 9.1, 11.0, 14.0, 18.0, 22.0, 27.0, 34.0, 42.0, 52.0,
               65.0, 81.0, 100.0, 125.0, 155.0, 190.0, 240.0, 300.0)

FAKE_MODELS = {
    "EVI-D30": FakeModel(
        "EVI-D30", 0x0001, 0x0402, (-880, 880), (-300, 300), 8.8, 12.0,
        tuple(3.33 * v for v in range(1, 25)),       # pan 3.33 x VV, 01..18 (section 7)
        tuple(2.5 * w for w in range(1, 21)),        # tilt 2.5 x WW, 01..14
        0x03FF, (2, 7), (0x1000, 0x9FFF)),
    "EVI-D70": FakeModel(
        "EVI-D70", 0x0001, 0x040E, (-2267, 2267), (-400, 1200), 13.33, 13.33,
        # section 7 marks the D70 table UNCONFIRMED; linear to ~100 deg/s pan (18) and ~90 deg/s tilt (17)
        tuple(100.0 * v / 24 for v in range(1, 25)),
        tuple(90.0 * w / 23 for w in range(1, 24)),
        0x4000, (0, 7), (0x1000, 0xC000)),
    "EVI-D100": FakeModel(
        "EVI-D100", 0x0001, 0x040D, (-1440, 1440), (-360, 360), 14.4, 14.4,
        _D100_TABLE, _D100_TABLE[:20],               # tilt to 14 = 125 deg/s
        0x4000, (0, 7), (0x1000, 0x8400)),
}
# The EVI-D31 answers as the D30 does (model id 04 02, the protocol sheet's model table).
FAKE_MODELS["EVI-D31"] = FAKE_MODELS["EVI-D30"]

# Zoom travel times are UNCONFIRMED (section 8): the fake crosses the optical range in
# ZOOM_FULL_RANGE_S[p] seconds at variable speed p, and at p = 7 for Zoom Direct.
ZOOM_FULL_RANGE_S = {p: 6.0 - 0.6 * p for p in range(8)}
ZOOM_STANDARD_SPEED = 3
FIELD_S = 1.0 / 60.0  # section 3.2: one video field (NTSC)
