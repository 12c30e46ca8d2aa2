"""Lattice geometry of the planning problem: the move stencil and the collision rule.

Host-side NumPy used by :func:`graph.build_problem` (the rays: :mod:`graph.rays`). Thesis,
docs/thesis.md section 1.3: a candidate must be joined to the current point by a straight line that
crosses no obstacle.

**Collision rule.** A move p -> q (integer pixels) is feasible iff every pixel whose *closed*
unit square the segment touches is inside the map and free in the inflated map (touching a
corner or an edge counts). The rule depends on q - p only, so the touched pixels are computed
once per offset (:func:`segment_cells`, exact integers) and tested for many sources with one
gather. Why this rule and what it guarantees: ``docs/design/graph.md``.

**Contact conventions** (``contact=``): ``"forbidden"`` is the rule above (a zero-clearance
contact is a collision; the default). ``"allowed"`` is the GPPC any-angle benchmarks' rule (Anya,
Theta*): a segment may touch blocked squares' edges and corners but not cross a blocked square's
interior, nor pass through the shared corner of two diagonally touching blocked squares, nor run
along an edge shared by two blocked squares. Pixel (x, y) is the square
``[x - 1/2, x + 1/2] x [y - 1/2, y + 1/2]`` around its centre in both. For a segment between pixel
centres (integers) the rule reduces exactly to :func:`segment_contacts`: every pixel whose *open*
square it meets must be free, and at every pixel corner it passes through, the two pixels it only
touches there must not both be blocked (an edge is never run along: its endpoints are not on a
grid line).
"""
from __future__ import annotations

import functools
import math

import numpy as np

__all__ = ["CONTACTS", "check_contact", "stencil_offsets", "segment_cells", "segment_corners", "segment_contacts", "segment_feasible", "EXACT_SCALE", "segments_feasible"]


#: The contact conventions of the collision rule, the default first (see the module docstring).
CONTACTS = ("forbidden", "allowed")


def stencil_offsets(spacing: int, radius: float, include_zero: bool = False) -> np.ndarray:
    """Lattice offsets (di, dj) with 0 < spacing * |(di, dj)| <= radius, sorted by length then angle.

    Args:
      include_zero: also the offset (0, 0) (first).
    Returns:
      int32 [n_off, 2].
    """
    r = int(math.floor(radius / spacing))
    di, dj = np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1), indexing="xy")
    di, dj = di.ravel(), dj.ravel()
    d2 = (di * di + dj * dj) * spacing * spacing
    keep = ((d2 > 0) | include_zero) & (d2 <= radius * radius + 1e-9)
    di, dj, d2 = di[keep], dj[keep], d2[keep]
    order = np.lexsort((np.arctan2(dj, di), d2))
    return np.stack([di[order], dj[order]], axis=1).astype(np.int32)


def segment_cells(dx: int, dy: int) -> np.ndarray:
    """Pixels whose closed unit square the segment (0, 0) -> (dx, dy) touches (exact integers).

    For each pixel column cx the segment's x-range inside ``[cx - 1/2, cx + 1/2]`` gives a y-range
    ``[ylo, yhi]``, and the touched rows are ``ceil(ylo - 1/2) .. floor(yhi + 1/2)``; all values are
    rationals with denominator 2|dx|, evaluated with integer floor division, so corners and edges
    count as touched exactly.

    Returns:
      int32 [n_cells, 2] of (cx, cy) offsets, both end pixels included.
    """
    dx, dy = int(dx), int(dy)
    if dx == 0:
        ys = np.arange(min(0, dy), max(0, dy) + 1)
        return np.stack([np.zeros_like(ys), ys], axis=1).astype(np.int32)
    adx = abs(dx)
    den = 2 * adx
    cx = np.arange(adx + 1, dtype=np.int64)           # one pixel column at a time, as one array
    x1 = np.maximum(0, 2 * cx - 1)                     # half-units
    x2 = np.minimum(2 * adx, 2 * cx + 1)
    n1, n2 = dy * x1, dy * x2                          # y = n / den
    nlo, nhi = np.minimum(n1, n2), np.maximum(n1, n2)
    cy_min = -((-(2 * nlo - den)) // (2 * den))        # ceil((2 nlo - den) / (2 den)); numpy's // floors
    cy_max = (2 * nhi + den) // (2 * den)              # floor((2 nhi + den) / (2 den))
    count = cy_max - cy_min + 1                        # rows per column, column by column, rows ascending
    col = np.repeat(cx, count)
    row = np.repeat(cy_min - np.cumsum(count) + count, count) + np.arange(int(count.sum()))
    return np.stack([(1 if dx > 0 else -1) * col, row], axis=1).astype(np.int32)


def segment_corners(dx: int, dy: int) -> np.ndarray:
    """Pixel corners strictly inside the segment (0, 0) -> (dx, dy), doubled: int32 [m, 2] of
    (2 x, 2 y), both odd, in path order.

    With g = gcd(|dx|, |dy|), dx = g u, dy = g v: the point t (dx, dy) is a corner (both
    coordinates in Z + 1/2) iff t = k / (2 g) with k odd and u, v both odd, so there are g corners
    (k = 1, 3, .., 2 g - 1) or none. Axis-aligned segments have none.
    """
    dx, dy = int(dx), int(dy)
    g = math.gcd(abs(dx), abs(dy))
    if g == 0 or dx == 0 or dy == 0:
        return np.zeros((0, 2), dtype=np.int32)
    u, v = dx // g, dy // g
    if u % 2 == 0 or v % 2 == 0:
        return np.zeros((0, 2), dtype=np.int32)
    k = np.arange(1, 2 * g, 2)
    return np.stack([k * u, k * v], axis=1).astype(np.int32)


def segment_contacts(dx: int, dy: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``contact="allowed"`` rule's pixels for the segment (0, 0) -> (dx, dy) (exact integers).

    Returns:
      cells: int32 [n, 2] (cx, cy) offsets of the pixels whose *open* square the segment meets
        (they must all be free); pairs: int32 [m, 2, 2], per pixel corner the segment passes
        through, the two pixels it only touches at that corner (they must not both be blocked).

    Why this is exact: the endpoints are pixel centres, so the segment is never on a grid line and
    meets a grid line either transversally away from a corner (it then enters the open squares on
    both sides) or at a corner (:func:`segment_corners`), where, not being axis-aligned, it passes
    from one open square to the diagonally opposite one and touches the other two only at that
    point. Hence the open-square pixels are :func:`segment_cells` less the corner-only pixels (a
    line through a square's corner that does not enter it near the corner misses its interior).
    """
    cells = segment_cells(dx, dy)
    corners = segment_corners(dx, dy)
    if len(corners) == 0:
        return cells, np.zeros((0, 2, 2), dtype=np.int32)
    sx, sy = (1 if dx > 0 else -1), (1 if dy > 0 else -1)
    # the pixels at corner c = corners / 2 are c + (+-1/2, +-1/2); the segment enters
    # c - (sx, sy) / 2 and c + (sx, sy) / 2 and only touches these two (integer halving: c +- 1/2 = (2c +- 1) // 2):
    b = np.stack([(corners[:, 0] + sx) // 2, (corners[:, 1] - sy) // 2], axis=1)
    d = np.stack([(corners[:, 0] - sx) // 2, (corners[:, 1] + sy) // 2], axis=1)
    pairs = np.stack([b, d], axis=1).astype(np.int32)  # [m, 2, 2]
    side = {tuple(c) for c in pairs.reshape(-1, 2).tolist()}
    keep = np.array([tuple(c) not in side for c in cells.tolist()])
    return cells[keep], pairs


def check_contact(value, owner: str = "build_problem", error=ValueError) -> str:
    """``value`` if it names a contact convention (:data:`CONTACTS`), else ``error`` naming them."""
    if not isinstance(value, str) or value not in CONTACTS:
        raise error(f"{owner} contact must be one of {', '.join(repr(c) for c in CONTACTS)}, got {value!r}")
    return value


def segment_feasible(inflated: np.ndarray, p, q, contact: str = "forbidden") -> bool:
    """The collision rule for one segment p -> q (integer pixel coordinates); a reference helper.

    Args:
      inflated: bool [H, W], True = blocked (outside the map counts as blocked).
      p, q: (x, y) pixels.
      contact: ``"forbidden"`` (no pixel whose closed square the segment touches may be blocked)
        or ``"allowed"`` (the any-angle rule, :func:`segment_contacts`).
    """
    check_contact(contact, "segment_feasible")
    (px, py), (qx, qy) = p, q
    h, w = inflated.shape

    def blocked(c):  # bool [...]: the pixels c [..., 2] are blocked or off the map
        inside = (c[..., 0] >= 0) & (c[..., 0] < w) & (c[..., 1] >= 0) & (c[..., 1] < h)
        return ~inside | inflated[np.clip(c[..., 1], 0, h - 1), np.clip(c[..., 0], 0, w - 1)]

    if contact == "forbidden":
        cells = segment_cells(qx - px, qy - py) + np.array([px, py])
        inside = (cells[:, 0] >= 0) & (cells[:, 0] < w) & (cells[:, 1] >= 0) & (cells[:, 1] < h)
        if not inside.all():
            return False
        return bool(~inflated[cells[:, 1], cells[:, 0]].any())
    cells, pairs = segment_contacts(qx - px, qy - py)
    origin = np.array([px, py])
    if blocked(cells + origin).any():
        return False
    return not bool(blocked(pairs + origin).all(axis=1).any())


#: Off-lattice endpoints are exact on the grid of multiples of 1 / EXACT_SCALE px (see
#: :func:`segments_feasible`). 64 = 2**6: such a coordinate is a float64 without rounding and its
#: decimal expansion has at most 6 digits, so the JSON files (waypoints rounded to 6 decimals)
#: hold it exactly.
EXACT_SCALE = 64


def _ragged(lo: np.ndarray, hi: np.ndarray):
    """(owner, value): every integer in [lo[i], hi[i]] (none where hi < lo), flattened, i ascending."""
    counts = np.maximum(hi - lo + 1, 0)
    owner = np.repeat(np.arange(len(lo)), counts)
    starts = np.cumsum(counts) - counts
    value = np.arange(int(counts.sum()), dtype=np.int64) - np.repeat(starts - lo, counts)
    return owner, value


def _checked_endpoints(p, q, contact: str, scale: int):
    """:func:`segments_feasible`'s endpoints as float [n, 2] each, or ValueError naming the bad one."""
    check_contact(contact, "segments_feasible")
    if scale < 2 or scale % 2:
        raise ValueError(f"segments_feasible scale must be an even integer >= 2, got {scale!r}")
    p = np.atleast_2d(np.asarray(p, dtype=np.float64))
    q = np.atleast_2d(np.asarray(q, dtype=np.float64))
    if p.shape != q.shape or p.shape[-1] != 2 or p.ndim != 2:
        raise ValueError(f"segments_feasible p and q must both be [n, 2] (x, y), got shapes {p.shape} and {q.shape}")
    scaled = np.concatenate([p, q]) * scale
    bad = ~np.isfinite(scaled).all(axis=1) | (np.abs(scaled) > 2.0 ** 40).any(axis=1)
    bad |= (np.rint(np.where(np.isfinite(scaled), scaled, 0)) != scaled).any(axis=1)
    if bad.any():
        i = int(np.nonzero(bad)[0][0])
        pt = np.concatenate([p, q])[i]
        raise ValueError(f"segments_feasible endpoint ({pt[0]!r}, {pt[1]!r}) px is not finite or not a multiple of "
                         f"1/{scale} px (round it to that grid first)")
    return p, q


def _segment_frame(p, q, scale: int):
    """Each segment in its own frame, in units of 1 / scale px: steep ones transposed to (y, x),
    then ordered by ascending x. (swap bool [n], X0, Y0, X1, Y1 int64 [n])."""
    P = np.rint(p * scale).astype(np.int64)
    Q = np.rint(q * scale).astype(np.int64)
    swap = np.abs(Q[:, 1] - P[:, 1]) > np.abs(Q[:, 0] - P[:, 0])  # steep: work in (y, x)
    P = np.where(swap[:, None], P[:, ::-1], P)
    Q = np.where(swap[:, None], Q[:, ::-1], Q)
    flip = Q[:, 0] < P[:, 0]  # x ascending
    P, Q = np.where(flip[:, None], Q, P), np.where(flip[:, None], P, Q)
    return swap, P[:, 0], P[:, 1], Q[:, 0], Q[:, 1]


def _column_range(X0, X1, S, H, contact: str):
    """The pixel columns [lo, hi] a segment's x-range [X0, X1] meets (units of 1 / S px, H = S / 2)."""
    if contact == "forbidden":
        # closed squares: columns with S cx - H <= X1 and S cx + H >= X0; rows likewise in y
        return -((H - X0) // S), (X1 + H) // S
    # open squares: columns with S cx - H < X1 and S cx + H > X0 (a point: strictly inside the slab)
    return (X0 - H) // S + 1, -((-(X1 + H)) // S) - 1


def _row_range(nlo, nhi, D, S, H, contact: str):
    """The pixel rows [lo, hi] of a segment's piece in one column, from its y * D range [nlo, nhi]."""
    den = S * D
    if contact == "forbidden":
        # ceil((nlo - H D) / (S D)) and floor((nhi + H D) / (S D))
        return -((H * D - nlo) // den), (nhi + H * D) // den
    # the smallest cy with nlo < (S cy + H) D and the largest with nhi > (S cy - H) D
    return (nlo - H * D) // den + 1, -((-(nhi + H * D)) // den) - 1


def segments_feasible(inflated: np.ndarray, p, q, contact: str = "forbidden", scale: int = EXACT_SCALE) -> np.ndarray:
    """The collision rule for many segments with off-lattice endpoints, exact; vectorised.

    The same rule as :func:`segment_feasible` (the module docstring: pixel (x, y) is the square
    ``[x - 1/2, x + 1/2] x [y - 1/2, y + 1/2]``, outside the map is blocked), for endpoints on the
    grid of multiples of ``1 / scale`` px instead of pixel centres. Every test is integer
    arithmetic on the coordinates times ``scale``, so corners, edges and tangencies are decided
    exactly. ``"forbidden"``: no pixel whose closed square the segment touches is blocked.
    ``"allowed"`` (GPPC): the segment crosses no blocked square's open interior, passes through no
    corner shared by two diagonally touching blocked squares (its endpoints included), and shares
    no piece of positive length with an edge between two blocked squares. For integer endpoints
    it equals :func:`segment_feasible` (tested, with a Fraction brute force for the rest).

    Method: segments steeper than 45 degrees are transposed (the rule is symmetric in x and y),
    so a segment meets at most three rows per pixel column; per column the y-range of the segment
    (a rational with denominator |dx|) gives the rows by integer floor division; corners are the
    grid-line crossings whose y is a half-integer; all segments go through one ragged gather.

    Args:
      inflated: bool [H, W], True = blocked.
      p, q: float [n, 2] (x, y) endpoints (or one (x, y) each), multiples of ``1 / scale`` px.
      contact: :data:`CONTACTS`.
      scale: an even integer >= 2.
    Returns:
      bool [n], True = feasible (n = 1 when p and q are single (x, y) points).
    Raises:
      ValueError: an endpoint that is not finite or not on the ``1 / scale`` grid, or a bad contact.
    """
    p, q = _checked_endpoints(p, q, contact, scale)
    n = len(p)
    if n == 0:
        return np.zeros(0, dtype=bool)
    h, w = inflated.shape
    blocked_pad = ~_padded_free(inflated, 1)  # one blocked ring: indices clipped to [-1, W] stay blocked
    S, H = np.int64(scale), np.int64(scale // 2)
    swap, X0, Y0, X1, Y1 = _segment_frame(p, q, scale)
    DX, DY = X1 - X0, Y1 - Y0          # DX >= |DY| >= 0
    D = np.maximum(DX, 1)              # y(X) = (Y0 D + (X - X0) DY) / D  (DX = 0: a point, DY = 0)

    flat = blocked_pad.ravel()
    wp = np.int64(w + 2)
    # pixel (u, v) of a segment's own frame is flat index u * su + v * sv + wp + 1 of blocked_pad;
    # endpoints within half a pixel of the map keep every touched pixel on the padded ring
    su, sv = np.where(swap, wp, 1), np.where(swap, 1, wp)
    inside = ((np.concatenate([p, q]) >= -0.5) & (np.concatenate([p, q]) <= np.array([w, h]) - 0.5)).all()

    def is_blocked(owner, u, v):  # (u, v): pixel column and row in the segment's own frame
        if inside:
            return flat[u * su[owner] + v * sv[owner] + wp + 1]
        sw = swap[owner]
        x, y = np.where(sw, v, u), np.where(sw, u, v)
        return blocked_pad[np.clip(y, -1, h) + 1, np.clip(x, -1, w) + 1]

    base = Y0 * D - X0 * DY  # y(X) D = base + X DY

    def numerators(owner, cx):  # y * D at the two ends of the segment's piece in column cx (closed clip)
        dy = DY[owner]
        na = base[owner] + np.maximum(X0[owner], S * cx - H) * dy
        nb = base[owner] + np.minimum(X1[owner], S * cx + H) * dy
        return np.minimum(na, nb), np.maximum(na, nb)

    hit = np.zeros(n, dtype=bool)
    c_lo, c_hi = _column_range(X0, X1, S, H, contact)
    # the columns in rounds of 4, 8, 16, ... from the X0 end; a segment found blocked is dropped
    # (the same answer as one pass, much less work when most segments are blocked early)
    nxt, width = c_lo.copy(), 4
    while True:
        sel = np.nonzero(~hit & (nxt <= c_hi))[0]
        if len(sel) == 0:
            break
        end = np.minimum(nxt[sel] + width - 1, c_hi[sel])
        oc, cx = _ragged(nxt[sel], end)
        oc = sel[oc]
        nxt[sel] = end + 1
        width *= 2
        k, cy = _ragged(*_row_range(*numerators(oc, cx), D[oc], S, H, contact))
        hit[oc[k][is_blocked(oc[k], cx[k], cy)]] = True
    if contact == "forbidden":
        return ~hit
    # the remaining tests only for the segments still free: index into them
    alive = np.nonzero(~hit)[0]
    X0, Y0, X1, DX, DY, D, swap, su, sv = (v[alive] for v in (X0, Y0, X1, DX, DY, D, swap, su, sv))  # is_blocked sees these
    hit_alive = np.zeros(len(alive), dtype=bool)
    # corners on the closed segment: grid lines X = S a + H in [X0, X1] where y is a half-integer too
    oa, a = _ragged(-((-(X0 - H)) // S), (X1 - H) // S)
    num = Y0[oa] * D[oa] + (S * a + H - X0[oa]) * DY[oa] - H * D[oa]
    on = num % (S * D[oa]) == 0
    oa, a, b = oa[on], a[on], num[on] // (S * D[oa[on]])
    squeeze = ((is_blocked(oa, a, b) & is_blocked(oa, a + 1, b + 1))
               | (is_blocked(oa, a + 1, b) & is_blocked(oa, a, b + 1)))
    hit_alive[oa[squeeze]] = True
    # along a grid line y = S m + H (DY = 0): the edges it shares a piece of positive length with
    line = (DY == 0) & ((Y0 - H) % S == 0) & (DX > 0)
    if line.any():
        sel = np.nonzero(line)[0]
        oe, cx = _ragged((X0[sel] - H) // S + 1, -((-(X1[sel] + H)) // S) - 1)
        oe = sel[oe]
        m = (Y0[oe] - H) // S
        shared = is_blocked(oe, cx, m) & is_blocked(oe, cx, m + 1)
        hit_alive[oe[shared]] = True
    hit[alive[hit_alive]] = True
    return ~hit


def _padded_free(inflated: np.ndarray, pad: int) -> np.ndarray:
    """bool [H + 2 pad, W + 2 pad]: free pixels, with a blocked border (nothing leaves the map)."""
    h, w = inflated.shape
    free = np.zeros((h + 2 * pad, w + 2 * pad), dtype=bool)
    free[pad : pad + h, pad : pad + w] = ~inflated
    return free


def _feasible_offsets(free_pad: np.ndarray, pad: int, src: np.ndarray, deltas: np.ndarray,
                      contact: str = "forbidden", mask: np.ndarray | None = None) -> np.ndarray:
    """bool [n_src, n_delta]: for each source pixel and pixel offset, the collision rule.

    Args:
      free_pad: :func:`_padded_free` of the inflated map; src: int [n_src, 2] (x, y) pixels;
      deltas: int [n_delta, 2] pixel offsets with |delta| <= pad - 1, so the gather stays on the
        padded grid; contact: :data:`CONTACTS`; mask: bool [n_src, n_delta], only these pairs are
        tested (the rest read False), or None for all.
    """
    out = np.zeros((len(src), len(deltas)), dtype=bool)
    for k, (dx, dy) in enumerate(deltas):
        rows = slice(None) if mask is None else np.nonzero(mask[:, k])[0]
        sx = src[rows, 0] + pad
        sy = src[rows, 1] + pad
        if mask is not None and len(sx) == 0:
            continue
        if contact == "forbidden":
            cells = segment_cells(dx, dy)
            ok = free_pad[sy[:, None] + cells[None, :, 1], sx[:, None] + cells[None, :, 0]].all(axis=1)
        else:
            cells, pairs = segment_contacts(dx, dy)
            ok = free_pad[sy[:, None] + cells[None, :, 1], sx[:, None] + cells[None, :, 0]].all(axis=1)
            if len(pairs):  # [n_src, m, 2]: the two corner-only pixels, free or not
                side = free_pad[sy[:, None, None] + pairs[None, :, :, 1], sx[:, None, None] + pairs[None, :, :, 0]]
                ok &= side.any(axis=2).all(axis=1)
        out[rows, k] = ok
    return out


def _feasible_pairs(free_pad: np.ndarray, pad: int, src: np.ndarray, deltas: np.ndarray,
                    contact: str = "forbidden") -> np.ndarray:
    """bool [n]: the collision rule for the segments src[i] -> src[i] + deltas[i], one gather.

    Args:
      free_pad, pad: as in :func:`_feasible_offsets`; src, deltas: int [n, 2] pixels, paired;
      contact: :data:`CONTACTS`.
    """
    if len(src) == 0:
        return np.zeros(0, dtype=bool)
    # each distinct offset's touched cells once (a move set repeats few offsets many times)
    uniq, inv = _unique_offsets(deltas)
    touched = [_touched(int(dx), int(dy), contact) for dx, dy in uniq]
    cells = _ragged_table([c for c, _ in touched], 2)
    pairs = None if contact == "forbidden" else _ragged_table([p for _, p in touched], (2, 2))
    src = np.asarray(src, dtype=np.int64)
    return np.concatenate([_feasible_chunk(free_pad, pad, src[a:b], inv[a:b], cells, pairs)
                           for a, b in _pieces(cells[1][inv])])


def _unique_offsets(deltas):
    """(int64 [u, 2] the distinct offsets, sorted as ``unique(axis=0)`` sorts; int64 [n] each
    one's index): by one scalar key per offset (``unique(axis=0)`` sorts rows, ~10x slower)."""
    deltas = np.asarray(deltas, dtype=np.int64).reshape(-1, 2)
    lo = deltas.min(0)
    span = int(deltas[:, 1].max() - lo[1]) + 1
    code, inv = np.unique((deltas[:, 0] - lo[0]) * span + (deltas[:, 1] - lo[1]), return_inverse=True)
    return np.stack([code // span + lo[0], code % span + lo[1]], axis=1), inv.reshape(-1)


def _pieces(counts):
    """[(a, b)]: consecutive ranges of items whose ``counts`` (int [n] cells each) sum to at most
    about :data:`PAIRS_CELLS` (one item more may end a piece): the gathers stay memory bounded
    whatever the number and length of the segments, with the same result."""
    cum = np.cumsum(counts)
    cuts = np.searchsorted(cum, np.arange(PAIRS_CELLS, cum[-1], PAIRS_CELLS, dtype=np.int64), side="right")
    bounds = [0, *np.unique(cuts).tolist(), len(counts)]
    return [(a, b) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


#: :func:`_feasible_pairs` gathers at most about this many touched cells at once.
PAIRS_CELLS = 1 << 24


def _feasible_chunk(free_pad, pad, src, inv, cells, pairs):
    """:func:`_feasible_pairs` for src [n, 2] whose offsets are ``inv`` [n] into the tables
    ``cells`` and ``pairs`` (:func:`_ragged_table`; pairs None under ``"forbidden"``)."""
    owner, pix = _ragged_take(cells, inv)
    pts = pix + src[owner] + pad  # [sum(counts), 2] (x, y) on the padded grid
    ok = np.bincount(owner[~free_pad[pts[:, 1], pts[:, 0]]], minlength=len(src)) == 0  # no touched cell blocked
    if pairs is not None and len(pairs[0]):
        p_owner, sides = _ragged_take(pairs, inv)
        side = sides + (src[p_owner] + pad)[:, None, :]  # [m, 2, 2]
        squeezed = ~free_pad[side[..., 1], side[..., 0]].any(axis=1)  # both corner-only pixels blocked
        ok &= np.bincount(p_owner[squeezed], minlength=len(src)) == 0
    return ok


@functools.lru_cache(maxsize=1 << 16)
def _touched(dx: int, dy: int, contact: str):
    """(cells, corner pairs) of one offset under a contact convention, computed once per process
    (the node sets test the same offsets from many sources); read-only arrays."""
    out = (segment_cells(dx, dy), None) if contact == "forbidden" else segment_contacts(dx, dy)
    for a in out:
        if a is not None:
            a.flags.writeable = False
    return out


def _ragged_table(per_unique, row_shape):
    """(flat [sum, *row_shape] int64, counts int64 [u]) of a list of row arrays."""
    row_shape = (row_shape,) if isinstance(row_shape, int) else tuple(row_shape)
    flat = np.concatenate([np.asarray(r, dtype=np.int64).reshape((-1,) + row_shape) for r in per_unique])
    return flat, np.array([len(r) for r in per_unique], dtype=np.int64)


def _ragged_take(table, inv):
    """(owner int64 [m], rows [m, *row_shape]): the rows of entry inv[i] of a :func:`_ragged_table`, for every i."""
    flat, counts_u = table
    first = (np.cumsum(counts_u) - counts_u)[inv]
    owner, index = _ragged(first, first + counts_u[inv] - 1)
    return owner, flat[index]
