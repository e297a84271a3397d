"""The per-cell binary Bayes filter: learnt by shared sightings, unlearnt by unshared ones, clamped."""

from __future__ import annotations

from hypothesis import given, strategies as st

from network.neighbourhood import NeighbourhoodConfig, NeighbourhoodMap


def test_shared_sightings_make_a_region_and_unshared_ones_unmake_it():
    m = NeighbourhoodMap(640, 480)
    assert m.neighbours() == [] and (m.cols, m.rows) == (10, 8)
    for _ in range(4):
        m.update("B", (9, 3), True)
    assert m.neighbours() == ["B"] and m.region("B") == [(9, 3)]
    assert m.region_centre("B") == (9.5 * 64, 3.5 * 64)
    for _ in range(8):
        m.update("B", (9, 3), False)
    assert m.neighbours() == [] and m.region_centre("B") is None


@given(st.lists(st.booleans(), max_size=200))
def test_log_odds_stay_clamped_so_any_cell_can_be_unlearnt_quickly(shared):
    cfg = NeighbourhoodConfig()
    m = NeighbourhoodMap(64, 64, cfg)
    for s in shared:
        m.update("X", (0, 0), s)
    assert -cfg.clamp <= m.know("X")[0, 0] <= cfg.clamp
    misses = 0
    while m.region("X"):
        m.update("X", (0, 0), False)
        misses += 1
    assert misses <= (cfg.clamp + 1.0) / -cfg.miss


def test_cells_are_clipped_to_the_view():
    m = NeighbourhoodMap(640, 480)
    assert m.cell_of(-5, 1000) == (0, 7) and m.cell_of(639.9, 0) == (9, 0)
