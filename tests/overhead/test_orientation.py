import math

import cv2
import pytest

from tests.overhead.conftest import still_world, true_homography
from vision.overhead.detect import CarSize, detect
from vision.overhead.fleet import FleetConfig, FleetTracker
from vision.overhead.orientation import nearest_direction, static_heading, wrap


def test_wrap_and_nearest_direction():
    assert wrap(3 * math.pi) == pytest.approx(-math.pi)
    assert nearest_direction(0.1, 3.0) == pytest.approx(0.1 - math.pi)
    assert nearest_direction(0.1, 0.5) == pytest.approx(0.1)


@pytest.mark.parametrize("colour", [[235, 235, 230], [30, 30, 32], [220, 200, 40]])
@pytest.mark.parametrize("heading", [-2.8, -1.2, 0.0, 0.9, 2.2])
def test_static_orientation_finds_the_front_of_a_still_car(colour, heading):
    tb = still_world([{"x": 0.55, "y": 0.4, "heading": heading, "colour": colour}])
    hom = true_homography(tb)
    tr = FleetTracker(FleetConfig(), hom, tb.size)
    rep = tr.identify(tb.render(0.0, 0), ["car"], 0.0)[0]
    assert abs(math.degrees(wrap(rep.heading - heading))) < 10.0


def test_black_car_needs_clahe_path():
    # A black car's median grey is below `dark_car`, so static_heading takes the CLAHE branch;
    # raising dark_car above any car's grey sends a white car the same way and it still works.
    tb = still_world([{"x": 0.55, "y": 0.4, "heading": 1.0}])
    gray = cv2.cvtColor(tb.render(0.0, 0), cv2.COLOR_BGR2GRAY)
    mpp = true_homography(tb).metres_per_pixel(320, 240)
    b = detect(gray, 110, CarSize(0.04 / mpp, 0.022 / mpp), close=7)[0]
    assert static_heading(gray, b, dark_car=0.0) == pytest.approx(static_heading(gray, b, dark_car=256.0), abs=1e-9)
