"""Per-model parameters of the Sony EVI-D30, EVI-D70 and EVI-D100 heads.

Every constant cites the protocol sheet (/work/shared/docs/protocols/visca.md)
section and, through it, the Sony technical manual it came from. Units are
the camera's native position units; degrees and deg/s for the tables.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from core.types import PanTiltLimits


@dataclass(frozen=True)
class ViscaModel:
    """What the driver needs to know about one camera model."""

    name: str
    model_id: int | None          # version-inquiry model field (sheet 4)
    pan_min: int                  # native units (sheet 6)
    pan_max: int
    tilt_min: int
    tilt_max: int
    pan_units_per_deg: float      # sheet 6
    tilt_units_per_deg: float
    max_pan_speed: int            # top VV byte (sheet 5)
    max_tilt_speed: int           # top WW byte
    pan_speeds_deg: tuple[float, ...]   # deg/s for VV = 1..max_pan_speed (sheet 7)
    tilt_speeds_deg: tuple[float, ...]  # deg/s for WW = 1..max_tilt_speed
    zoom_max: int                 # optical tele end, native units (sheet 8)
    zoom_speed_min: int           # variable zoom speed p range (sheet 8)
    zoom_speed_max: int
    focus_far: int = 0x1000       # Focus Direct range, far end .. near end (sheet 8)
    focus_near: int = 0x8400

    def pan_deg(self, units: float) -> float:
        return units / self.pan_units_per_deg

    def tilt_deg(self, units: float) -> float:
        return units / self.tilt_units_per_deg

    def limits(self) -> PanTiltLimits:
        """Mechanical range in REP-103 radians: VISCA +pan is right, so the pan range flips (sheet 6)."""
        return PanTiltLimits(
            pan_min=-math.radians(self.pan_deg(self.pan_max)),
            pan_max=-math.radians(self.pan_deg(self.pan_min)),
            tilt_min=math.radians(self.tilt_deg(self.tilt_min)),
            tilt_max=math.radians(self.tilt_deg(self.tilt_max)),
            max_pan_rate=math.radians(self.pan_speeds_deg[-1]),
            max_tilt_rate=math.radians(self.tilt_speeds_deg[-1]),
            zoom_min=0.0,
            zoom_max=1.0,
        )


# EVI-D100 native speed table, deg/s for bytes 01..18 [D100-TM p.44] (sheet 7).
_D100_SPEEDS = (2.0, 2.4, 3.0, 3.7, 4.7, 6.1, 7.4, 9.1, 11.0, 14.0, 18.0, 22.0,
                27.0, 34.0, 42.0, 52.0, 65.0, 81.0, 100.0, 125.0, 155.0, 190.0, 240.0, 300.0)

EVI_D30 = ViscaModel(
    name="EVI-D30",
    model_id=0x0402,                 # [Player sonyevid30.cc MODEL_D3X] (sheet 4)
    pan_min=-880, pan_max=880,       # FC90..0370, -100..+100 deg [D70-TM p.57-58], [D100-TM p.45]
    tilt_min=-300, tilt_max=300,     # FED4..012C, -25..+25 deg (same)
    pan_units_per_deg=8.8, tilt_units_per_deg=12.0,  # sheet 6
    max_pan_speed=0x18, max_tilt_speed=0x14,         # [D100-TM p.44] D30 column (sheet 5)
    pan_speeds_deg=tuple(round(3.33 * v, 2) for v in range(1, 0x19)),   # linear 3.33 x VV [D100-TM p.44]
    tilt_speeds_deg=tuple(2.5 * w for w in range(1, 0x15)),             # linear 2.5 x WW (same)
    zoom_max=0x03FF, zoom_speed_min=2, zoom_speed_max=7,                 # [D70-TM p.54], [D100-TM p.42]
    focus_far=0x1000, focus_near=0x9FFF,                                 # same pages (sheet 8)
)

EVI_D70 = ViscaModel(
    name="EVI-D70",
    model_id=0x040E,                 # UNCONFIRMED (sheet 4): a mismatch is only logged
    pan_min=-2267, pan_max=2267,     # F725..08DB, -170..+170 deg [D70-TM p.41-42, p.51]
    tilt_min=-400, tilt_max=1200,    # FE70..04B0, -30..+90 deg, image flip off (same)
    pan_units_per_deg=13.33, tilt_units_per_deg=13.33,  # 0.075 deg/unit [D70-TM p.51]
    max_pan_speed=0x18, max_tilt_speed=0x17,            # [D70-TM p.41-42]
    # UNCONFIRMED (sheet 7): the D70 step table was not retrieved; D30-shaped linear table scaled to the
    # quoted maxima of about 100 deg/s pan and 90 deg/s tilt.
    pan_speeds_deg=tuple(round(100.0 * v / 0x18, 2) for v in range(1, 0x19)),
    tilt_speeds_deg=tuple(round(90.0 * w / 0x17, 2) for w in range(1, 0x18)),
    zoom_max=0x4000, zoom_speed_min=0, zoom_speed_max=7,  # optical 18x tele 4000 [D70-TM p.51, p.54]
    focus_far=0x1000, focus_near=0xC000,                  # [D70-TM p.51, p.54] (sheet 8)
)

EVI_D100 = ViscaModel(
    name="EVI-D100",
    model_id=0x040D,                 # [Player sonyevid30.cc MODEL_D100] (sheet 4)
    pan_min=-1440, pan_max=1440,     # FA60..05A0, -100..+100 deg [D100-TM p.45]
    tilt_min=-360, tilt_max=360,     # FE98..0168, -25..+25 deg (same)
    pan_units_per_deg=14.4, tilt_units_per_deg=14.4,  # sheet 6
    max_pan_speed=0x18, max_tilt_speed=0x14,          # [D100-TM p.44], [HD1-TM p.28]
    pan_speeds_deg=_D100_SPEEDS,
    tilt_speeds_deg=_D100_SPEEDS[:0x14],              # tilt uses the same table up to 14 (sheet 7)
    zoom_max=0x4000, zoom_speed_min=0, zoom_speed_max=7,  # optical 10x 4000 [D100-TM p.42]
    focus_far=0x1000, focus_near=0x8400,                  # near end 10 cm [D100-TM p.42] (sheet 8)
)

MODELS: dict[str, ViscaModel] = {m.name: m for m in (EVI_D30, EVI_D70, EVI_D100)}
# The EVI-D31 is the D30's twin: same model id 04 02, ranges and speed table (protocol sheet, model table).
MODELS["EVI-D31"] = EVI_D30


def model_by_id(model_id: int) -> ViscaModel | None:
    for m in MODELS.values():
        if m.model_id == model_id:
            return m
    return None


def speed_byte(table: tuple[float, ...], deg_per_s: float) -> int:
    """The speed byte (1-based) whose table speed is nearest `deg_per_s` (geometric tables: compare in log)."""
    target = max(abs(deg_per_s), 1e-9)
    best = min(range(len(table)), key=lambda i: abs(math.log(table[i]) - math.log(target)))
    return best + 1
