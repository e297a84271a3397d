"""Stage 2 of seed 004: groups of 2-4 eligible blobs, coded as chain codes, matched against the markers' models.

Sequences are grown from each eligible blob through nearby ones, each step
coded in the sequence's own axes (the mean strip axis). The axis has two
senses; the code in one is the other's turned by two (0<->2, 1<->3), and a
match in one sense only says which way is the robot's front. A group is the
set of its blobs' track ids; its likelihood is the product of its pairs'
geometric likelihoods and its blobs' shape likelihoods (section 5.4.2).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from vision.markers.geometry import group_axis, in_axes, pair_likelihood
from vision.markers.model import MarkerModel, ModelPattern, model_patterns, step_code
from vision.markers.strips import StripBlob

MIN_PAIR = 0.02  # a step below this likelihood is not a marker's step


@dataclass
class Pattern:
    """A matched group: its blobs, likelihood, and per robot the senses (+1/-1) and model strips it matched."""

    blobs: tuple[StripBlob, ...]
    likelihood: float
    matches: dict[str, list[tuple[int, ModelPattern, tuple[StripBlob, ...]]]] = field(default_factory=dict)

    @property
    def key(self) -> frozenset[int]:
        return frozenset(b.track_id for b in self.blobs)

    @property
    def robots(self) -> set[str]:
        return set(self.matches)


class PatternMatcher:
    """Finds every group of eligible blobs that matches a model pattern of some marker."""

    def __init__(self, markers: list[MarkerModel], reach: float = 3.0) -> None:
        self.markers = {m.name: m for m in markers}
        self.table = model_patterns(markers)
        self.max_len = max(len(m.points) for m in markers)
        self.reach = reach  # strip heights: farthest neighbour a step may go to
        self.side_spacing = max(m.side_spacing for m in markers)

    def match(self, blobs: list[StripBlob]) -> list[Pattern]:
        eligible = [b for b in blobs if b.shape_likelihood > 0.0]
        n = len(eligible)
        # Steps between each pair, coded in the pair's own axis (the group's is refined below).
        steps: dict[tuple[int, int], float] = {}
        for i in range(n):
            a = eligible[i]
            for j in range(n):
                if i == j:
                    continue
                b = eligible[j]
                h = 0.5 * (a.length + b.length)
                if abs(a.cx - b.cx) > self.reach * h or abs(a.cy - b.cy) > self.reach * h:
                    continue
                du, dv = in_axes(a, b, group_axis([a, b]))
                code = step_code(du, dv)
                if code is None:
                    continue
                lik = pair_likelihood(a, b, code, du, dv, self.side_spacing)
                if lik >= MIN_PAIR:
                    steps[(i, j)] = lik
        nbrs: dict[int, list[int]] = {}
        for (i, j) in steps:
            nbrs.setdefault(i, []).append(j)
        found: dict[frozenset[int], Pattern] = {}

        tried: set[frozenset[int]] = set()

        def visit(path: list[int]) -> None:
            # A set of blobs is scored once, in the first order that reaches it (a path and its reverse are
            # the same group; the model holds every order of its strips).
            if len(path) >= 2:
                key = frozenset(path)
                if key not in tried:
                    tried.add(key)
                    self._score(path, eligible, steps, found)
            if len(path) == self.max_len:
                return
            for j in nbrs.get(path[-1], ()):
                if j not in path:
                    path.append(j)
                    visit(path)
                    path.pop()

        for i in nbrs:
            visit([i])
        return list(found.values())

    def _score(self, path: list[int], eligible: list[StripBlob], steps, found) -> None:
        seq = [eligible[i] for i in path]
        axis = group_axis(seq)
        codes = []
        for a, b in zip(seq, seq[1:]):
            du, dv = in_axes(a, b, axis)
            code = step_code(du, dv)
            if code is None:
                return
            codes.append(code)
        colours = tuple(b.colour for b in seq)
        hits = []
        for sense, cc in ((1, tuple(codes)), (-1, tuple((c + 2) % 4 for c in codes))):
            for mp in self.table.get((cc, colours), ()):
                hits.append((sense, mp))
        if not hits:
            return
        lik = 1.0
        for i, j in zip(path, path[1:]):
            lik *= steps[(i, j)]
        for b in seq:
            lik *= b.shape_likelihood
        key = frozenset(b.track_id for b in seq)
        pat = found.get(key)
        if pat is None:
            pat = found[key] = Pattern(tuple(seq), lik)
        elif lik > pat.likelihood:
            pat.likelihood = lik
        for sense, mp in hits:
            lst = pat.matches.setdefault(mp.robot, [])
            if len(lst) < 4:
                lst.append((sense, mp, tuple(seq)))
