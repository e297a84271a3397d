"""The renderer: ground truth agrees with what a simple detector finds, depth is metric, camera moves as told."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from core.types import Intrinsics
from fakes.camera_model import noise_sigma_table
from fakes.render import Renderer
from fakes.world import World
from fakes.world_file import DEFAULT_WORLD, load_world, world_from_dict

pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")  # no nan/inf leaks from the ray maths
W, H, HFOV = 320, 240, math.radians(60)


# The geometry tests look through an ideal camera (every effect of the camera model off, flat surfaces):
# they check where things are drawn; tests/fakes/test_camera_model.py checks what the camera does.
IDEAL_CAMERA = {"auto_exposure": {"enabled": False}, "auto_white_balance": {"enabled": False},
                "motion_blur": False, "defocus": 0.0, "vignetting": 0.0, "distortion": {"k1": 0.0, "k2": 0.0},
                "jpeg_quality": 0}
IDEAL_OVERRIDES = ["camera.auto_exposure.enabled=false", "camera.auto_white_balance.enabled=false",
                   "camera.motion_blur=false", "camera.defocus=0", "camera.vignetting=0", "camera.distortion.k1=0",
                   "camera.jpeg_quality=0", "camera_noise.shot=0", "room.floor.grain=0", "room.wall_grain=0"]


def _world(robot=(1.0, 3.0, 0.0), targets=(), noise=2.0, **extra) -> World:
    data = {"robot": {"x": robot[0], "y": robot[1], "theta": robot[2]},
            "targets": [dict(t, gloss=t.get("gloss", 0.0)) for t in targets],
            "camera_noise": {"sigma": noise, "shot": 0.0}, "camera": IDEAL_CAMERA,
            "room": {"wall_grain": 0.0, "floor": {"grain": 0.0}}}
    data.update(extra)
    return World(world_from_dict(data), seed=3)


def _ball(x, y, z=None, size=0.2, colour=(220, 30, 30), name="ball", shape="ball"):
    t = {"name": name, "shape": shape, "colour": list(colour), "size": size, "path": {"waypoints": [[x, y]]}}
    if z is not None:
        t["height"] = z
    return t


def _red_mask(img: np.ndarray) -> np.ndarray:
    """A deliberately simple colour threshold (BGR): red clearly above green and blue."""
    b, g, r = (img[:, :, k].astype(np.int32) for k in range(3))
    return ((r > 60) & (r > 2 * g + 20) & (r > 2 * b + 20)).astype(np.uint8)


def _centroid(mask: np.ndarray) -> tuple[float, float]:
    m = cv2.moments(mask, binaryImage=True)
    assert m["m00"] > 0, "nothing detected"
    return m["m10"] / m["m00"], m["m01"] / m["m00"]


@pytest.mark.parametrize("ball, robot, pan, tilt", [
    ((3.0, 3.0, None), (1.0, 3.0, 0.0), 0.0, 0.0),  # straight ahead on the floor
    ((3.5, 3.9, 0.4), (1.0, 3.0, 0.0), 0.0, 0.0),  # off to the left, in the air
    ((2.5, 2.4, None), (1.0, 3.0, 0.0), 0.0, -0.2),  # right, camera tilted down
    ((4.0, 5.0, 0.9), (2.0, 2.0, 0.5), 0.3, 0.25),  # robot turned, head panned and tilted up
    ((6.0, 3.0, None), (1.0, 3.0, 0.0), 0.05, 0.0),  # far and small
])
def test_detected_ball_centroid_is_within_one_pixel_of_projected_centre(ball, robot, pan, tilt):
    w = _world(robot, [_ball(*ball)])
    w.head.pan, w.head.tilt = pan, tilt
    img, depth, truth = Renderer(w, W, H, HFOV).render(0.0)
    tp = truth.target("ball")
    assert tp.visible_fraction == 1.0 and tp.centre is not None
    mask = _red_mask(img)
    cx, cy = _centroid(mask)
    assert abs(cx - tp.centre[0]) < 1.0 and abs(cy - tp.centre[1]) < 1.0
    x, y, bw, bh = cv2.boundingRect(mask)
    assert np.allclose((x, y, bw, bh), tp.box, atol=1)


def _silhouette_centre(centre, distance, radius, k: Intrinsics) -> tuple[float, float]:
    """Centre of a sphere's image: an ellipse, its major axis radial, from f tan(a - rho) to f tan(a + rho).

    Off the optical axis it lies a little outward of the projected centre (perspective), which a
    centroid detector measures; for a 0.2 m ball at 1 m that shift stays under about 0.5 px in the middle
    of a 160 px image but grows towards the corners.
    """
    du, dv = centre[0] - k.cx, centre[1] - k.cy
    r_img = math.hypot(du, dv)
    if r_img < 1e-9:
        return centre
    a = math.atan(r_img / k.fx)
    rho = math.asin(radius / distance)
    mid = k.fx * (math.tan(a + rho) + math.tan(a - rho)) / 2.0
    return k.cx + du / r_img * mid, k.cy + dv / r_img * mid


@settings(max_examples=25, deadline=None)
@given(st.floats(1.0, 5.0), st.floats(-0.45, 0.45), st.floats(0.1, 1.2), st.floats(0.1, 0.4),
       st.floats(-0.3, 0.3), st.floats(-0.3, 0.3))
def test_centroid_within_one_pixel_anywhere_in_view(ahead, angle, z, size, pan, tilt):
    """Property: wherever a whole ball lands in the image, the detector's centroid is within 1 px of where
    the exact perspective geometry puts the centre of its silhouette."""
    x, y = 1.0 + ahead * math.cos(angle), 3.0 + ahead * math.sin(angle)
    w = _world(targets=[_ball(x, y, max(z, size / 2), size=size)])
    w.head.pan, w.head.tilt = pan, tilt
    r = Renderer(w, 160, 120, HFOV)
    img, _, truth = r.render(0.0)
    tp = truth.target(0)
    assume(tp.box is not None and tp.pixels >= 30 and tp.visible_fraction == 1.0)
    bx, by, bw, bh = tp.box
    assume(bx > 0 and by > 0 and bx + bw < 160 and by + bh < 120)  # wholly inside the frame
    cx, cy = _centroid(_red_mask(img))
    ex, ey = _silhouette_centre(tp.centre, tp.distance, size / 2, r.intrinsics)
    assert abs(cx - ex) < 1.0 and abs(cy - ey) < 1.0


def test_projected_centre_matches_the_pinhole_model_vision_uses():
    w = _world((1.0, 3.0, 0.0), [_ball(3.0, 2.5, 0.8)])
    w.head.height = 0.5
    _, _, truth = Renderer(w, W, H, HFOV).render(0.0)
    k = Intrinsics.from_fov(W, H, HFOV)
    # Camera looks along +x from (1, 3, 0.5): right is -y, down is -z.
    u = k.cx + k.fx * (3.0 - 2.5) / 2.0
    v = k.cy + k.fy * (0.5 - 0.8) / 2.0
    assert truth.target(0).centre == pytest.approx((u, v))
    assert truth.target(0).camera_bearing == pytest.approx(math.atan2(-0.5, 2.0))


def test_depth_is_metres_along_the_optical_axis():
    w = _world((1.0, 3.0, 0.0), [_ball(3.0, 3.0, 0.5, size=0.2)], noise=0.0)
    w.head.height, w.head.forward = 0.5, 0.0
    img, depth, truth = Renderer(w, W, H, HFOV).render(0.0)
    assert depth.dtype == np.float32 and depth.shape == (H, W) and np.all(depth > 0)
    assert depth[H // 2, W // 2] == pytest.approx(2.0 - 0.1, abs=2e-3)  # front of the ball
    k = Intrinsics.from_fov(W, H, HFOV)
    row = H - 5  # floor, straight below the optical axis
    assert depth[row, W // 2] == pytest.approx(0.5 * k.fy / (row - k.cy), rel=1e-4)
    assert depth[H // 2 - 20, W // 2] == pytest.approx(8.0 - 1.0, rel=1e-4)  # east wall, 7 m ahead


def test_occluder_hides_ball_in_frame_truth():
    ball = _ball(4.0, 3.0, 0.5)
    full = _world(targets=[ball], occluders=[{"x": 2.5, "y": 3.0, "width": 1.0, "height": 1.5,
                                               "angle": math.pi / 2}])
    _, _, truth = Renderer(full, W, H, HFOV).render(0.0)
    tp = truth.target(0)
    assert tp.box is None and tp.visible_fraction == 0.0 and tp.pixels == 0 and tp.centre is not None
    assert not full.truth(0).visible
    half = _world(targets=[ball], occluders=[{"x": 2.5, "y": 3.25, "width": 0.5, "height": 1.5,
                                              "angle": math.pi / 2}])  # covers only the left half
    img, _, truth = Renderer(half, W, H, HFOV).render(0.0)
    tp = truth.target(0)
    assert 0.3 < tp.visible_fraction < 0.7
    assert int(_red_mask(img).sum()) == pytest.approx(tp.pixels, abs=0.05 * tp.pixels + 3)


def test_rays_parallel_to_surfaces_are_clean_misses():
    """An odd-width image has a pixel column whose rays are exactly parallel to an east-west panel."""
    w = _world(targets=[_ball(3.0, 3.0, 0.5, shape="disc")], noise=0.0,
               occluders=[{"x": 2.5, "y": 2.0, "width": 1.0, "height": 1.5, "angle": 0.0}],
               distractors=[{"shape": "patch", "x": 6.0, "y": 6.0, "size": 0.5}])
    img, depth, truth = Renderer(w, 161, 121, HFOV).render(0.0)
    assert np.isfinite(depth).all() and truth.target(0).visible_fraction == 1.0


def test_pan_left_moves_the_ball_right_and_tilt_up_moves_it_down():
    w = _world(targets=[_ball(3.0, 3.0, 0.5)], noise=0.0)
    r = Renderer(w, W, H, HFOV)
    u0, v0 = r.render(0.0)[2].target(0).centre
    w.head.pan = 0.1
    u1, v1 = _centroid(_red_mask(r.render(0.0)[0]))
    w.head.pan, w.head.tilt = 0.0, 0.1
    u2, v2 = _centroid(_red_mask(r.render(0.0)[0]))
    assert u1 > u0 + 20 and abs(v1 - v0) < 2
    assert v2 > v0 + 20 and abs(u2 - u0) < 2


def test_zoom_narrows_the_field_of_view():
    w = _world(targets=[_ball(4.0, 3.0, 0.5)], noise=0.0)
    r = Renderer(w, W, H, HFOV, zoom_ratio=3.0)
    wide = r.render(0.0)[2].target(0).pixels
    w.head.zoom = 1.0
    assert r.intrinsics_at(1.0).fx == pytest.approx(3.0 * r.intrinsics.fx)
    tele = r.render(0.0)[2].target(0).pixels
    assert tele / wide == pytest.approx(9.0, rel=0.1)


def test_disc_facing_camera_and_person_shapes():
    w = _world(targets=[_ball(3.0, 3.6, 0.6, size=0.3, colour=(220, 30, 30), shape="disc", name="disc"),
                        {"name": "bob", "shape": "person", "colour": [30, 30, 220], "size": 0.45,
                         "path": {"waypoints": [[4.0, 2.2]]}}])
    img, _, truth = Renderer(w, W, H, HFOV).render(0.0)
    disc = truth.target("disc")
    cx, cy = _centroid(_red_mask(img))
    assert abs(cx - disc.centre[0]) < 1.0 and abs(cy - disc.centre[1]) < 1.0
    bob = truth.target("bob")
    x, y, bw, bh = bob.box
    assert bh > 1.2 * bw  # a torso is taller than wide
    assert x <= bob.centre[0] <= x + bw and y <= bob.centre[1] <= y + bh
    assert w.truth("bob").distance == pytest.approx(math.dist((1.0, 3.0, 0.5), (4.0, 2.2, 1.7 * 0.645)))


def test_lighting_brightness_and_drift():
    dim = _world(noise=0.0, lighting={"brightness": 0.5})
    bright = _world(noise=0.0)
    m_dim = Renderer(dim, 80, 60, HFOV).render(0.0)[0].mean()
    m_bright = Renderer(bright, 80, 60, HFOV).render(0.0)[0].mean()
    assert m_dim == pytest.approx(m_bright / 2, rel=0.02)
    drift = _world(noise=0.0, lighting={"drift": {"amplitude": 0.3, "period": 4.0}})
    r = Renderer(drift, 80, 60, HFOV)
    peak, trough = r.render(1.0)[0].mean(), r.render(3.0)[0].mean()
    assert peak / trough == pytest.approx(1.3 / 0.7, rel=0.03)


def test_noise_sigma_and_seeding():
    quiet = _world(noise=0.0)
    r = Renderer(quiet, 80, 60, HFOV)
    assert np.array_equal(r.render(0.0)[0], r.render(0.0)[0])
    noisy = _world(noise=5.0)
    r = Renderer(noisy, 160, 120, HFOV)
    a, b = r.render(0.0)[0].astype(float), r.render(0.0)[0].astype(float)
    # read noise only (shot 0, unit gain): 5 grey levels in the darks, less where the level is higher
    clean = Renderer(_world(noise=0.0), 160, 120, HFOV).render(0.0)[0]
    sigma = noise_sigma_table(5.0, 0.0, 1.0)[clean]
    assert np.std(a - b) == pytest.approx(math.sqrt(2 * np.mean(sigma ** 2)), rel=0.1)


def test_distractors_are_drawn_where_declared():
    w = _world(robot=(4.0, 3.0, 0.0), noise=0.0,
               distractors=[{"shape": "patch", "colour": [30, 90, 200], "x": 8.0, "y": 3.0, "z": 0.5,
                             "size": 0.6}])
    img, _, _ = Renderer(w, W, H, HFOV).render(0.0)
    b, g, r = (img[:, :, k].astype(int) for k in range(3))
    blue = (b > 2 * r) & (b > g + 40)
    cx, cy = _centroid(blue.astype(np.uint8))
    assert abs(cx - (W - 1) / 2) < 1.0 and abs(cy - (H - 1) / 2) < 1.0  # patch centre on the optical axis


def test_cached_static_layer_gives_the_same_image_as_a_fresh_render(monkeypatch):
    """The static layer is kept once it comes twice in a row (the camera stood still), then reused; a
    moving camera's layer is never copied aside. Either way the picture is a fresh render's."""
    import fakes.render as render_mod

    rooms = []
    real = render_mod.draw_room
    monkeypatch.setattr(render_mod, "draw_room", lambda *a, **k: rooms.append(1) or real(*a, **k))
    spec = load_world(DEFAULT_WORLD, ["camera_noise.sigma=0", "camera_noise.shot=0",  # the camera's loops
                                      "camera.auto_exposure.enabled=false",  # would tell the 3rd frame from a 1st
                                      "camera.auto_white_balance.enabled=false"])
    w = World(spec)
    r = Renderer(w, 160, 120, HFOV)
    r.render(0.0)
    for t in (3.0, 6.0):  # the ball moves, the camera does not: drawn again once, then reused
        w.step(3.0)
        cached = r.render(t)
    assert len(rooms) == 2
    fresh = Renderer(w, 160, 120, HFOV).render(6.0)
    assert np.array_equal(cached[0], fresh[0]) and np.array_equal(cached[1], fresh[1])
    assert cached[2] == fresh[2]
    w.head.pan += 0.2  # moved: drawn afresh, not from the kept layer
    before = len(rooms)
    moved = r.render(6.0)
    assert len(rooms) == before + 1
    fresh = Renderer(w, 160, 120, HFOV).render(6.0)
    assert np.array_equal(moved[0], fresh[0]) and moved[2] == fresh[2]


def test_an_object_reaching_behind_the_camera_is_intersected_only_where_it_can_appear(monkeypatch):
    """A crate beside the robot straddles the camera plane: its bounding sphere could only say "the whole
    image". The clipped hull bounds it to where it can show, and the picture is the one a whole-image
    intersection of every object gives."""
    data = {"robot": {"x": 2.0, "y": 3.0, "theta": 0.0}, "camera_noise": {"sigma": 0.0},
            "obstacles": [{"shape": "box", "x": 2.3, "y": 2.5, "size": [1.4, 0.3], "height": 0.8},
                          {"shape": "cylinder", "x": 2.4, "y": 3.6, "radius": 0.5, "height": 1.0}],
            "occluders": [{"x": 3.5, "y": 3.2, "width": 1.2, "height": 1.0, "angle": 0.6}],
            "targets": [_ball(3.2, 2.9)]}
    import fakes.shapes as shapes

    sizes: dict[str, list[int]] = {}
    for kind in ("box", "cylinder", "panel", "sphere"):
        inner = getattr(shapes, kind)

        def spy(o, dx, *rest, _inner=inner, _kind=kind):
            sizes.setdefault(_kind, []).append(dx.size)
            return _inner(o, dx, *rest)

        monkeypatch.setattr(shapes, kind, spy)
    w = _world(**{k: v for k, v in data.items() if k not in ("robot", "targets", "camera_noise")},
               robot=(2.0, 3.0, 0.0), targets=data["targets"], noise=0.0)
    w.head.height = 0.4
    img, depth, truth = Renderer(w, W, H, HFOV).render(0.0)
    assert max(sizes["box"]) < W * H / 4 and max(sizes["cylinder"]) < W * H / 2  # not the whole frame
    sizes.clear()
    brute = Renderer(w, W, H, HFOV)
    brute._hull_box = lambda *a: (0, 0, W, H)
    brute._screen_box = lambda *a: (0, 0, W, H)
    img2, depth2, truth2 = brute.render(0.0)
    assert min(sizes["box"]) == W * H  # the reference really intersected everything everywhere
    assert np.array_equal(img, img2) and np.array_equal(depth, depth2) and truth == truth2
    assert truth.target("ball").pixels > 0


def _pose_rays(x, y, z, yaw, pitch, w, h, hfov, margin=0):
    """Intrinsics, camera axes and pixel rays (optical-axis component 1), `margin` px beyond the frame too."""
    k = Intrinsics.from_fov(w, h, hfov)
    cy_, sy_, cp, sp = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch)
    fwd, right, down = (cp * cy_, cp * sy_, sp), (sy_, -cy_, 0.0), (sp * cy_, sp * sy_, -cp)
    a = ((np.arange(-margin, w + margin) - k.cx) / k.fx)[None, :]
    b = ((np.arange(-margin, h + margin) - k.cy) / k.fy)[:, None]
    rays = [(a * right[i] + b * down[i] + fwd[i]).astype(np.float32) for i in range(3)]
    return k, (fwd, right, down), rays


@settings(max_examples=40, deadline=None)
@given(st.floats(0.05, 7.95), st.floats(0.05, 5.95), st.floats(0.05, 2.45), st.floats(-math.pi, math.pi),
       st.floats(-1.4, 1.4), st.sampled_from([(320, 240, 1.05), (161, 121, 0.6), (64, 48, 2.2)]))
def test_the_room_planes_cover_every_pixel_with_the_face_its_ray_leaves_through(x, y, z, yaw, pitch, size):
    """Each face is drawn exactly where the pixel rays leave the room through it (every pixel gets a face;
    a different one only on a pixel beside the edge between two faces), from any pose inside the room."""
    from fakes.room_planes import draw_room, room_faces

    w_, h_, hfov = size
    spec = load_world(DEFAULT_WORLD)
    k, (fwd, right, down), (dx, dy, dz) = _pose_rays(x, y, z, yaw, pitch, w_, h_, hfov, margin=1)
    faces = room_faces(spec, 0)
    img, ids, tmp = np.zeros((h_, w_, 3), np.uint8), np.zeros((h_, w_), np.uint8), np.zeros((h_, w_, 3), np.uint8)
    draw_room(faces, (x, y, z), fwd, right, down, k, img, tmp, ids)
    assert ids.max() < len(faces)  # every pixel covered
    room = spec.room
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t = np.stack([np.where(dz < 0, -z / dz, np.inf), np.where(dz > 0, (room.wall_height - z) / dz, np.inf),
                      np.where(dx < 0, -x / dx, np.inf), np.where(dx > 0, (room.width - x) / dx, np.inf),
                      np.where(dy < 0, -y / dy, np.inf), np.where(dy > 0, (room.depth - y) / dy, np.inf)])
    padded = np.argmin(t, axis=0)  # faces in room_faces' order: floor, ceiling, west, east, south, north
    assert [f.name for f in faces] == ["floor", "ceiling", "west", "east", "south", "north"]
    want = padded[1:-1, 1:-1]
    edge = np.zeros_like(want, bool)  # pixels with a neighbour (8-connected, in or beside the frame) on another face
    for oy in range(3):
        for ox in range(3):
            edge |= padded[oy:oy + h_, ox:ox + w_] != want
    assert np.all((ids == want) | edge)
    assert np.mean(ids == want) > 0.97


def test_an_object_through_a_wall_is_cut_by_it_whether_or_not_the_depth_is_read():
    """Without the depth image the room's depth is worked out only behind objects that reach out of the room:
    a panel through the east wall and a ball sunk in the floor show only their parts inside, as with it."""
    w = _world(robot=(5.0, 3.0, 0.0), targets=[_ball(6.5, 3.0, z=0.0, size=0.4)], noise=0.0,
               occluders=[{"x": 8.0, "y": 2.4, "width": 1.0, "height": 1.5, "angle": 0.0, "colour": [40, 160, 60]}])
    img_d, depth, truth_d = Renderer(w, W, H, HFOV, depth=True).render(0.0)
    img, _, truth = Renderer(World(w.spec, seed=3), W, H, HFOV, depth=False).render(0.0)
    assert np.array_equal(img, img_d) and truth == truth_d
    def green(im):
        g = im[:, :, 1].astype(int)
        return (g > im[:, :, 2] + 40) & (g > im[:, :, 0] + 40)

    inside = _world(robot=(5.0, 3.0, 0.0), noise=0.0,  # the same panel, only its half inside the room
                    occluders=[{"x": 7.75, "y": 2.4, "width": 0.5, "height": 1.5, "angle": 0.0,
                                "colour": [40, 160, 60]}])
    cut = green(Renderer(inside, W, H, HFOV, depth=False).render(0.0)[0])
    seen = green(img)
    assert cut.sum() > 500 and np.count_nonzero(seen != cut) <= 0.02 * cut.sum()
    assert 0.4 < truth.target(0).visible_fraction < 0.9  # the floor hides the ball's lower half (seen from above)


def test_a_room_pixel_shows_its_face_texture_at_the_point_its_ray_meets():
    from fakes.room_planes import draw_room, room_faces

    spec = load_world(DEFAULT_WORLD)
    pose = (2.3, 2.7, 0.5, 0.4, -0.3)
    k, (fwd, right, down), (dx, dy, dz) = _pose_rays(*pose, W, H, HFOV)
    faces = room_faces(spec, 0)
    img, ids, tmp = np.zeros((H, W, 3), np.uint8), np.zeros((H, W), np.uint8), np.zeros((H, W, 3), np.uint8)
    draw_room(faces, pose[:3], fwd, right, down, k, img, tmp, ids)
    checked = 0
    for row, col in [(H - 10, W // 2), (H - 40, 30), (20, W - 20), (60, W // 3)]:
        f = faces[ids[row, col]]
        ray = np.array([dx[row, col], dy[row, col], dz[row, col]], float)
        n, org = np.array(f.normal), np.array(f.origin)
        lam = n @ (org - np.array(pose[:3])) / (n @ ray)
        p = np.array(pose[:3]) + lam * ray - org
        s_, t_ = p @ np.array(f.u) * f.k - 0.5, p @ np.array(f.v) * f.k - 0.5
        want = cv2.getRectSubPix(f.texture.astype(np.float32), (1, 1), (float(s_), float(t_)))[0, 0]
        assert np.abs(img[row, col].astype(float) - want).max() <= 1.5, (f.name, row, col)
        checked += 1
    assert checked == 4 and len({ids[r, c] for r, c in [(H - 10, W // 2), (20, W - 20)]}) == 2


@settings(max_examples=60, deadline=None)
@given(st.tuples(st.floats(-2.0, 2.0), st.floats(-2.0, 2.0), st.floats(0.0, 2.0)),
       st.floats(0.05, 1.0), st.floats(0.0, 0.8), st.floats(0.1, 1.5), st.integers(0, 2**32 - 1))
def test_cylinder_hits_lie_on_its_surface_with_outward_unit_normals(origin, r, z0, height, seed):
    """Where a ray hits (finite t), the point is on the side wall or a cap, the normal is that surface's
    and faces the ray; the rays come from anywhere (inside, above, beside)."""
    from fakes import shapes

    z1 = z0 + height
    rng = np.random.default_rng(seed)
    d = rng.uniform(-1, 1, (3, 16, 16)).astype(np.float32)
    t, nx, ny, nz = shapes.cylinder(origin, *d, 0.0, 0.0, r, z0, z1)
    hit = np.isfinite(t)
    assume(hit.any())
    p = [origin[k] + t[hit] * d[k][hit] for k in range(3)]
    n = np.stack([np.broadcast_to(v, t.shape)[hit] for v in (nx, ny, nz)])
    radial = np.hypot(p[0], p[1])
    on_side = np.isclose(radial, r, atol=1e-3) & (p[2] >= z0 - 1e-3) & (p[2] <= z1 + 1e-3)
    on_cap = (radial <= r + 1e-3) & (np.isclose(p[2], z0, atol=1e-3) | np.isclose(p[2], z1, atol=1e-3))
    assert np.all(on_side | on_cap) and np.all(t[hit] > 0)
    assert np.allclose(np.linalg.norm(n, axis=0), 1.0, atol=1e-3)
    facing = n[0] * d[0][hit] + n[1] * d[1][hit] + n[2] * d[2][hit]
    outside = (np.hypot(*origin[:2]) > r) | (origin[2] > z1) | (origin[2] < z0)
    if outside:
        assert np.all(facing <= 1e-6)  # seen from outside: the normal faces back along the ray
