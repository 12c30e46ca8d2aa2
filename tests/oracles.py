"""Exact oracles shared by several test files (tests/ is on pytest's pythonpath).

The contact convention "allowed" (GPPC, Anya, Theta*) decided with Fractions by brute force:
pixel (x, y) is the closed square [x - 1/2, x + 1/2] x [y - 1/2, y + 1/2] around its centre.
"""
import math
from fractions import Fraction

HALF = Fraction(1, 2)


# ------------------------------------------------------------------------------------------------
# The exact brute force, one blocked square at a time (Fractions; any rational endpoints)
# ------------------------------------------------------------------------------------------------
def crosses_interior(p, q, cx, cy):
    """Does the closed segment p-q meet the *open* square of pixel (cx, cy)? (Liang-Barsky with
    strict inequalities: the t-intervals are open, intersected with the closed [0, 1].)"""
    lo, hi = None, None  # the open t-interval (lo, hi) of the lines' slabs
    for a0, d, c in ((p[0], q[0] - p[0], cx), (p[1], q[1] - p[1], cy)):
        e0, e1 = Fraction(c) - HALF, Fraction(c) + HALF
        if d == 0:
            if not (e0 < a0 < e1):
                return False
            continue
        t0, t1 = sorted(((e0 - a0) / d, (e1 - a0) / d))
        lo = t0 if lo is None else max(lo, t0)
        hi = t1 if hi is None else min(hi, t1)
    if lo is None:  # a point segment strictly inside
        return True
    return lo < hi and lo < 1 and hi > 0


def on_segment(p, q, c):
    """Is the point c on the closed segment p-q? (exact)"""
    cross = (q[0] - p[0]) * (c[1] - p[1]) - (q[1] - p[1]) * (c[0] - p[0])
    if cross != 0:
        return False
    return (min(p[0], q[0]) <= c[0] <= max(p[0], q[0])) and (min(p[1], q[1]) <= c[1] <= max(p[1], q[1]))


def runs_along(p, q, axis, line, lo, hi):
    """Does the segment share a piece of positive length with the grid edge {axis = line} x [lo, hi]?"""
    other = 1 - axis
    if not (p[axis] == line and q[axis] == line):
        return False
    a, b = sorted((p[other], q[other]))
    return min(b, hi) > max(a, lo)


def brute_allowed(blocked, p, q):
    """The GPPC any-angle rule by brute force: False iff the segment crosses a blocked square's
    interior, passes through the shared corner of two diagonally touching blocked squares, or runs
    along an edge shared by two blocked squares. Off the map counts as blocked."""
    h, w = blocked.shape
    p = (Fraction(p[0]), Fraction(p[1]))
    q = (Fraction(q[0]), Fraction(q[1]))

    def is_blocked(x, y):
        return not (0 <= x < w and 0 <= y < h) or bool(blocked[y, x])

    x0, x1 = math.floor(min(p[0], q[0])) - 1, math.ceil(max(p[0], q[0])) + 1
    y0, y1 = math.floor(min(p[1], q[1])) - 1, math.ceil(max(p[1], q[1])) + 1
    for cx in range(x0, x1 + 1):
        for cy in range(y0, y1 + 1):
            if not is_blocked(cx, cy):
                continue
            if crosses_interior(p, q, cx, cy):
                return False
            corner = (cx + HALF, cy + HALF)  # the corner this square shares with (cx + 1, cy + 1)
            if is_blocked(cx + 1, cy + 1) and on_segment(p, q, corner):
                return False
            corner = (cx + HALF, cy - HALF)  # shared with (cx + 1, cy - 1)
            if is_blocked(cx + 1, cy - 1) and on_segment(p, q, corner):
                return False
            if is_blocked(cx + 1, cy) and runs_along(p, q, 0, cx + HALF, cy - HALF, cy + HALF):
                return False
            if is_blocked(cx, cy + 1) and runs_along(p, q, 1, cy + HALF, cx - HALF, cx + HALF):
                return False
    return True
