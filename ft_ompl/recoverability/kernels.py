"""Compiled loops of the certified recoverability grid (DESIGN.md section 14).

Everything here works on a regular grid of closed boxes over the joint space of a planar 3R:
joint j has `count[j]` boxes of side `step[j]` (radians) starting at `origin[j]`; a joint that
wraps covers exactly 2π, so box `count[j] - 1` touches box 0. Box arrays are uint8, shaped
(count[0], count[1], count[2]) and passed flattened (C order), 1 = the property holds.

Kernels:
- `classify_free`: conservative and optimistic free tests of every box, one q3 column per
  (q1, q2) cell by interval arithmetic on the blocked directions of each link;
- `goal_segments`, `label_slice`, `ensure_slab`, `ft_lazy`, `materialize`: per lock joint and
  slab (computed on first use), 8-connected components of the slab's free boxes (union-find
  over runs), which of them hold a goal configuration, and so the FT bits of the boxes;
- `astar_chain_lazy`: best-first search of a chain of touching (26-connected) FT boxes;
  `bfs_chain_2d` the same in the slice of a locked joint (recovery);
- `segment_ok`, `segment_ok_lazy`: exact traversal of a straight segment through the grid
  (every point must lie in a closed box that is set; faces, edges and corners are shared).

Units: radians for joint values, the scenario's length unit for links and obstacles.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
from numba import njit

TWO_PI = 2.0 * math.pi
_ANG_EPS = 1e-9  # radians: widens conservative blocked intervals, shrinks optimistic ones
_START = 28  # BFS parent code of a start box
_GOAL = 254  # BFS mark of a not yet reached goal box


@njit(cache=True, inline="always")
def _wrap(x):
    """x wrapped to [-π, π)."""
    return (x + math.pi) % TWO_PI - math.pi


@njit(cache=True, inline="always")
def blocked_half_width(dist, rho, length):
    """Half-width (rad) of the closed interval of directions φ, centred on the direction of the
    disk centre, for which the segment base + t (cos φ, sin φ), t ∈ [0, length], comes within
    `rho` of the centre, seen from a base at distance `dist` > rho. -1 when no direction does.

    The distance from the centre to the segment grows with the angle β between the segment and
    the centre's direction, so the blocked set is |β| ≤ β_max: the tangent angle asin(rho/dist)
    when the tangent point is within reach (dist² − rho² ≤ length²), else the angle at which the
    segment's end touches the disk (law of cosines)."""
    tan2 = dist * dist - rho * rho
    if tan2 <= length * length:
        return math.asin(rho / dist)
    arg = (dist * dist + length * length - rho * rho) / (2.0 * dist * length)
    if arg > 1.0:
        return -1.0
    return math.acos(arg)


@njit(cache=True, inline="always")
def _link_blocked(bx, by, e, phi, w, length, reach, ox, oy, orad, conservative):
    """Is a link with base in the disk (bx, by; e), direction in [phi − w, phi + w] and the given
    length blocked by any obstacle disk? conservative=True: "may collide" (some configuration
    could touch, the box is not certified free); False: "certainly collides" (every one does)."""
    for m in range(ox.shape[0]):
        vx = ox[m] - bx
        vy = oy[m] - by
        dist = math.hypot(vx, vy)
        if conservative:
            rho = orad[m] + e
        else:
            rho = orad[m] - e - 1e-9 * reach
            if rho <= 0.0:
                continue
        if dist - rho > length:
            continue  # culled: out of the link's reach
        if dist <= rho:
            return True
        beta = blocked_half_width(dist, rho, length)
        if beta < 0.0:
            continue
        off = abs(_wrap(phi - math.atan2(vy, vx)))
        if conservative:
            if off <= beta + w + _ANG_EPS:
                return True
        else:
            if off + w <= beta - _ANG_EPS:
                return True
    return False


@njit(cache=True, inline="always")
def _clear_range(col, n, origin, step, wraps, center, half):
    """Set col[i] = 0 for the boxes whose centre q satisfies |q − center| ≤ half modulo 2π."""
    if half < 0.0:
        return
    if wraps:
        lo = math.ceil((center - half - origin) / step - 0.5)
        hi = math.floor((center + half - origin) / step - 0.5)
        if hi - lo + 1 >= n:
            for i in range(n):
                col[i] = 0
            return
        for i in range(lo, hi + 1):
            col[i % n] = 0
        return
    top = origin + n * step
    m0 = math.floor((origin - center - half) / TWO_PI) - 1
    m1 = math.ceil((top - center + half) / TWO_PI) + 1
    for m in range(m0, m1 + 1):
        c = center + m * TWO_PI
        lo = max(0, math.ceil((c - half - origin) / step - 0.5))
        hi = min(n - 1, math.floor((c + half - origin) / step - 0.5))
        for i in range(lo, hi + 1):
            col[i] = 0


@njit(cache=True)
def classify_free(origin, step, count, wraps, links, link_radius, ox, oy, orad, cons_out, opt_out):
    """Conservative and optimistic free bits of every box (DESIGN.md section 14).

    Over a box of half-widths d = step / 2 around its centre, link 1's base is fixed, link 2's
    base (joint 2) is within l1·d1 of its centre position (arc length bounds chord length); link
    k's direction is within d1 + … + dk of its centre direction (joint 3 within (|p3c| + l2·d2)·d1 + l2·d2 when the
    distance of the centre's joint 3 from the base is |p3c|). A link is conservatively blocked when its direction
    window meets the blocked interval of the disk inflated by the base uncertainty (and the link
    radius), optimistically blocked when the window lies inside the blocked interval of the disk
    deflated by it. Links 1 and 2 do not depend on q3, so each (q1, q2) cell classifies its whole
    q3 column: link 3's blocked directions become one interval of q3 centres per obstacle.

    cons_out, opt_out: (count0, count1, count2) uint8, written (1 = free)."""
    l1, l2, l3 = links[0], links[1], links[2]
    reach = l1 + l2 + l3
    rad = orad + link_radius
    d0, d1, d2 = 0.5 * step[0], 0.5 * step[1], 0.5 * step[2]
    n2 = count[2]
    for i0 in range(count[0]):
        q1 = origin[0] + (i0 + 0.5) * step[0]
        c1 = _link_blocked(0.0, 0.0, 0.0, q1, d0, l1, reach, ox, oy, rad, True)
        o1 = _link_blocked(0.0, 0.0, 0.0, q1, d0, l1, reach, ox, oy, rad, False)
        p2x = l1 * math.cos(q1)
        p2y = l1 * math.sin(q1)
        e2 = l1 * d0
        for i1 in range(count[1]):
            q2 = origin[1] + (i1 + 0.5) * step[1]
            phi2 = q1 + q2
            cons = cons_out[i0, i1]
            opt = opt_out[i0, i1]
            c2 = c1 or _link_blocked(p2x, p2y, e2, phi2, d0 + d1, l2, reach, ox, oy, rad, True)
            o2 = o1 or _link_blocked(p2x, p2y, e2, phi2, d0 + d1, l2, reach, ox, oy, rad, False)
            for i2 in range(n2):
                cons[i2] = 0 if c2 else 1
                opt[i2] = 0 if o2 else 1
            p3x = p2x + l2 * math.cos(phi2)
            p3y = p2y + l2 * math.sin(phi2)
            # joint 3 = R(q1) (l1 e_x + l2 u(q2)): turning q1 by ≤ d0 moves it by at most its
            # distance from the base (≤ |p3c| + l2·d1 over the box) times d0, turning q2 by ≤ d1
            # by at most l2·d1 (arc length bounds chord length)
            e3 = (math.hypot(p3x, p3y) + l2 * d1) * d0 + l2 * d1
            w3 = d0 + d1 + d2
            for m in range(ox.shape[0]):
                vx = ox[m] - p3x
                vy = oy[m] - p3y
                dist = math.hypot(vx, vy)
                alpha = math.atan2(vy, vx)
                if not c2:
                    rho = rad[m] + e3
                    if dist - rho <= l3:
                        if dist <= rho:
                            cons[:] = 0
                        else:
                            beta = blocked_half_width(dist, rho, l3)
                            if beta >= 0.0:
                                _clear_range(cons, n2, origin[2], step[2], wraps[2], alpha - phi2,
                                             beta + w3 + _ANG_EPS)
                if not o2:
                    rho = rad[m] - e3 - 1e-9 * reach
                    if rho > 0.0 and dist - rho <= l3:
                        if dist <= rho:
                            opt[:] = 0
                        else:
                            beta = blocked_half_width(dist, rho, l3)
                            if beta >= 0.0:
                                _clear_range(opt, n2, origin[2], step[2], wraps[2], alpha - phi2,
                                             beta - w3 - _ANG_EPS)


# --- union-find -------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def _find(parent, x):
    root = x
    while parent[root] != root:
        root = parent[root]
    while parent[x] != root:
        nxt = parent[x]
        parent[x] = root
        x = nxt
    return root


@njit(cache=True, inline="always")
def _union(parent, a, b):
    ra = _find(parent, a)
    rb = _find(parent, b)
    if ra != rb:
        if ra < rb:
            parent[rb] = ra
        else:
            parent[ra] = rb


@njit(cache=True)
def label_slice(free2, wrap_a, wrap_b, labels, run_buf):
    """Label the 8-connected components of a 2-D slice of closed boxes (closed boxes sharing a
    corner share a point), with wrap-around on the axes that wrap. Union-find over runs of free
    boxes along axis b. labels (na, nb) int32 is written: component id ≥ 0 or -1 (not free).
    run_buf: (na * nb // 2 + na + 1, 3) int32 scratch. Returns the number of components."""
    na, nb = free2.shape
    nruns = 0
    row_first = np.empty(na + 1, np.int32)
    for a in range(na):
        row_first[a] = nruns
        b = 0
        while b < nb:
            if free2[a, b]:
                s = b
                while b < nb and free2[a, b]:
                    b += 1
                run_buf[nruns, 0] = a
                run_buf[nruns, 1] = s
                run_buf[nruns, 2] = b - 1
                nruns += 1
            else:
                b += 1
    row_first[na] = nruns
    parent = np.arange(nruns).astype(np.int32)
    for a in range(na):
        f, l = row_first[a], row_first[a + 1]
        # the seam of axis b: the row's last and first runs touch
        if wrap_b and l - f >= 2 and run_buf[f, 1] == 0 and run_buf[l - 1, 2] == nb - 1:
            _union(parent, f, l - 1)
        if a + 1 < na:
            a2 = a + 1
        elif wrap_a and na > 2:
            a2 = 0
        else:
            continue
        f2, l2 = row_first[a2], row_first[a2 + 1]
        for r in range(f, l):
            s1, e1 = run_buf[r, 1], run_buf[r, 2]
            for r2 in range(f2, l2):
                s2, e2 = run_buf[r2, 1], run_buf[r2, 2]
                touch = s2 <= e1 + 1 and s1 <= e2 + 1
                if not touch and wrap_b:
                    touch = (e1 == nb - 1 and s2 == 0) or (e2 == nb - 1 and s1 == 0)
                if touch:
                    _union(parent, r, r2)
    # compact labels
    comp = np.full(nruns, -1, np.int32)
    ncomp = 0
    for a in range(na):
        for b in range(nb):
            labels[a, b] = -1
    for r in range(nruns):
        root = _find(parent, r)
        if comp[root] < 0:
            comp[root] = ncomp
            ncomp += 1
        lab = comp[root]
        for b in range(run_buf[r, 1], run_buf[r, 2] + 1):
            labels[run_buf[r, 0], b] = lab
    return ncomp


@njit(cache=True, inline="always")
def _cell(u, n, wraps):
    """Index of the box containing grid coordinate u (floor), wrapped or -1 when outside."""
    i = math.floor(u)
    if wraps:
        return i % n
    if i == n and u <= n + 1e-9:
        return n - 1  # the closed upper face of the last box
    if i < 0 or i >= n:
        return -1
    return i


@njit(cache=True)
def goal_segments(p0, p1, joint, origin, step, count, wraps):
    """Clip every goal-manifold polyline segment (p0[k] → p1[k], unwrapped radians) to the slabs of
    `joint` it crosses. Returns (S, 8) float rows: slab, u_lo, u_hi (the covered lock range in
    slab units, within [0, 1]), then the two other joints' grid coordinates at both clipped ends
    (a0, b0, a1, b1), then the segment id; rows sorted by slab."""
    ja = 1 if joint == 0 else 0
    jb = 1 if joint == 2 else 2
    rows = []
    for k in range(p0.shape[0]):
        u0 = (p0[k, joint] - origin[joint]) / step[joint]
        du = (p1[k, joint] - p0[k, joint]) / step[joint]
        if wraps[joint]:
            u0 = u0 % count[joint]
        u1 = u0 + du
        lo, hi = min(u0, u1), max(u0, u1)
        for s in range(math.floor(lo - 1e-9), math.floor(hi + 1e-9) + 1):
            # parameter range of the segment inside the closed slab [s, s + 1]
            if abs(du) < 1e-15:
                if u0 < s - 1e-12 or u0 > s + 1 + 1e-12:
                    continue
                t0, t1 = 0.0, 1.0
            else:
                ta = (s - u0) / du
                tb = (s + 1 - u0) / du
                t0 = max(0.0, min(ta, tb))
                t1 = min(1.0, max(ta, tb))
                if t0 > t1:
                    continue
            if wraps[joint]:
                slab = s % count[joint]
            else:
                if s < 0 or s >= count[joint]:
                    continue
                slab = s
            ulo = min(u0 + t0 * du, u0 + t1 * du) - s
            uhi = max(u0 + t0 * du, u0 + t1 * du) - s
            row = np.empty(8)
            row[0] = slab
            row[1] = max(0.0, ulo)
            row[2] = min(1.0, uhi)
            for e in range(2):
                t = t0 if e == 0 else t1
                qa = p0[k, ja] + t * (p1[k, ja] - p0[k, ja])
                qb = p0[k, jb] + t * (p1[k, jb] - p0[k, jb])
                row[3 + 2 * e] = (qa - origin[ja]) / step[ja]
                row[4 + 2 * e] = (qb - origin[jb]) / step[jb]
            row[7] = k
            rows.append(row)
    out = np.empty((len(rows), 8))
    for r in range(len(rows)):
        out[r] = rows[r]
    if out.shape[0]:
        order = np.argsort(out[:, 0], kind="mergesort")
        out = out[order]
    return out


@njit(cache=True)
def _slab_goal_ok(labels, ncomp, segs, start, stop, na, nb, wrap_a, wrap_b, conservative, tol):
    """(ncomp,) bool: which components of one labelled slab are goal-connected (see
    `ensure_slab`)."""
    ok = np.zeros(ncomp, np.bool_)
    if conservative:
        # per component, the union of the covered lock ranges must be [0, 1]
        lab = np.full(stop - start, -1, np.int64)
        for r in range(start, stop):
            ia0 = _cell(segs[r, 3], na, wrap_a)
            ib0 = _cell(segs[r, 4], nb, wrap_b)
            ia1 = _cell(segs[r, 5], na, wrap_a)
            ib1 = _cell(segs[r, 6], nb, wrap_b)
            if ia0 < 0 or ib0 < 0 or ia1 < 0 or ib1 < 0:
                continue
            l0 = labels[ia0, ib0]
            if l0 >= 0 and l0 == labels[ia1, ib1]:
                lab[r - start] = l0
        keys = np.empty(stop - start)
        for r in range(stop - start):
            keys[r] = lab[r] * 4.0 + segs[start + r, 1]  # sort by component, then lower end
        order = np.argsort(keys)
        cur = -1
        reach = 0.0
        for o in order:
            c = lab[o]
            if c < 0:
                continue
            if c != cur:
                cur = c
                reach = 0.0
            if segs[start + o, 1] <= reach + 1e-12:
                reach = max(reach, segs[start + o, 2])
                if reach >= 1.0 - 1e-12:
                    ok[c] = True
    else:
        for r in range(start, stop):
            amin = min(segs[r, 3], segs[r, 5]) - tol
            amax = max(segs[r, 3], segs[r, 5]) + tol
            bmin = min(segs[r, 4], segs[r, 6]) - tol
            bmax = max(segs[r, 4], segs[r, 6]) + tol
            for ua in range(math.floor(amin), math.floor(amax) + 1):
                ia = _cell(ua + 0.5, na, wrap_a)
                if ia < 0:
                    continue
                for ub in range(math.floor(bmin), math.floor(bmax) + 1):
                    ib = _cell(ub + 0.5, nb, wrap_b)
                    if ib < 0:
                        continue
                    l0 = labels[ia, ib]
                    if l0 >= 0:
                        ok[l0] = True
    return ok


# --- search -------------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def _step(i, d, n, wraps):
    j = i + d
    if wraps:
        return j % n
    if j < 0 or j >= n:
        return -1
    return j


@njit(cache=True, inline="always")
def _heuristic(i0, i1, i2, targets, count, wraps):
    """Smallest Chebyshev distance (boxes, wrapping) to any of the target boxes (T, 3)."""
    best = 1 << 60
    for t in range(targets.shape[0]):
        d = 0
        for k in range(3):
            i = i0 if k == 0 else (i1 if k == 1 else i2)
            x = abs(i - targets[t, k])
            if wraps[k]:
                x = min(x, count[k] - x)
            d = max(d, x)
        best = min(best, d)
    return best


@njit(cache=True)
def bfs_chain_2d(ok2, wrap_a, wrap_b, start, goals):
    """The same search in a 2-D slice (8-connected): flat indices of a chain of ok2 cells from
    `start` to one of `goals` (empty when unreachable)."""
    na, nb = ok2.shape
    flat = ok2.ravel()
    m = np.zeros(flat.size, np.uint8)
    for g in goals:
        if flat[g]:
            m[g] = _GOAL
    if not flat[start]:
        return np.zeros(0, np.int64)
    queue = np.empty(flat.size + 1, np.int64)
    head, tail = 0, 0
    found = -1
    if m[start] == _GOAL:
        found = start
    m[start] = _START
    queue[tail] = start
    tail += 1
    while found < 0 and head < tail:
        c = queue[head]
        head += 1
        a, b = c // nb, c % nb
        for code in range(9):
            if code == 4:
                continue
            da, db = code // 3 - 1, code % 3 - 1
            ja = _step(a, da, na, wrap_a)
            jb = _step(b, db, nb, wrap_b)
            if ja < 0 or jb < 0:
                continue
            nc = ja * nb + jb
            if not flat[nc]:
                continue
            if m[nc] == _GOAL:
                m[nc] = code + 1
                found = nc
                break
            if m[nc] == 0:
                m[nc] = code + 1
                queue[tail] = nc
                tail += 1
    if found < 0:
        return np.zeros(0, np.int64)
    chain = [found]
    c = found
    while m[c] != _START:
        code = m[c] - 1
        da, db = code // 3 - 1, code % 3 - 1
        a, b = c // nb, c % nb
        c = _step(a, -da, na, wrap_a) * nb + _step(b, -db, nb, wrap_b)
        chain.append(c)
    out = np.empty(len(chain), np.int64)
    for k in range(len(chain)):
        out[k] = chain[len(chain) - 1 - k]
    return out


@njit(cache=True, inline="always")
def _point_in_ok_box(ok, count, wraps, u, fixed_axis, fixed_index, tol):
    """Some closed box containing grid point u (within tol on each axis) is ok; a point outside
    the grid of a joint with limits is in none. On `fixed_axis` (≥ 0) only box `fixed_index`."""
    lo = np.empty(3, np.int64)
    hi = np.empty(3, np.int64)
    for k in range(3):
        if k == fixed_axis:
            lo[k] = fixed_index
            hi[k] = fixed_index
            continue
        r = math.floor(u[k] + 0.5)
        if abs(u[k] - r) <= tol:
            lo[k], hi[k] = r - 1, r
        else:
            lo[k] = math.floor(u[k])
            hi[k] = lo[k]
        if not wraps[k]:
            if u[k] < -tol or u[k] > count[k] + tol:
                return False
            lo[k] = max(lo[k], 0)
            hi[k] = min(hi[k], count[k] - 1)
    for i0 in range(lo[0], hi[0] + 1):
        for i1 in range(lo[1], hi[1] + 1):
            for i2 in range(lo[2], hi[2] + 1):
                j0 = i0 % count[0] if wraps[0] else i0
                j1 = i1 % count[1] if wraps[1] else i1
                j2 = i2 % count[2] if wraps[2] else i2
                if ok[j0, j1, j2]:
                    return True
    return False


@njit(cache=True)
def segment_ok(ok, count, wraps, ua, ub, fixed_axis, fixed_index):
    """True iff every point of the straight segment ua → ub (grid coordinates, unwrapped) lies in
    a closed box that is ok — exact traversal: the segment is cut at every grid plane it crosses;
    each piece between two cuts lies in the closed boxes containing its midpoint (one box, or two
    when the piece runs inside a grid plane), so the piece is valid iff one of them is ok, and a
    cut point belongs to the closures of both pieces around it. A segment through a shared edge
    or corner of two ok boxes is therefore valid, one that touches a box that is not ok only at
    points also covered by ok boxes too; one that enters a box that is not ok is not. Points
    within 1e-9 grid units of an ok box count as in it, so that a piece running along a face is
    not lost to rounding (1e-9 grid units is 2·10⁻¹¹ rad at 1°, below the free tests' angular
    margin of 1e-9 rad)."""
    ts = [0.0, 1.0]
    for k in range(3):
        if k == fixed_axis:
            continue
        a, b = ua[k], ub[k]
        if b == a:
            continue
        lo, hi = min(a, b), max(a, b)
        for p in range(math.ceil(lo), math.floor(hi) + 1):
            t = (p - a) / (b - a)
            if 0.0 < t < 1.0:
                ts.append(t)
    tarr = np.sort(np.array(ts))
    u = np.empty(3)
    for k in range(3):
        u[k] = ua[k]
    if not _point_in_ok_box(ok, count, wraps, u, fixed_axis, fixed_index, 1e-9):
        return False
    for idx in range(tarr.size - 1):
        if tarr[idx + 1] - tarr[idx] <= 0.0:
            continue
        tm = 0.5 * (tarr[idx] + tarr[idx + 1])
        for k in range(3):
            u[k] = ua[k] + tm * (ub[k] - ua[k])
        if not _point_in_ok_box(ok, count, wraps, u, fixed_axis, fixed_index, 1e-9):
            return False
    return True


# --- lazy recoverability: per (joint, slab) on first use ------------------------------------------


@njit(cache=True)
def ensure_slab(free, rec, done, joint, s, count, wraps, segs, first, conservative, tol):
    """Compute, once, which free boxes of slab s of `joint` are recoverable (bit `joint` of rec;
    DESIGN.md section 14). The slab's free boxes are labelled in 8-connected components.
    Conservative (free = certified free boxes): a component is goal-connected when goal-manifold
    segments whose both clipped ends lie in its boxes cover every lock value c of the slab's
    range (the goal configuration with q_joint = c then lies in the component for every c: the
    recovery exists whatever the exact lock value). Optimistic (free = not provably blocked):
    when any goal segment of the slab meets one of its boxes (bounding box widened by `tol` grid
    units). segs: `goal_segments` rows of all joints, sorted by (joint, slab);
    first[joint, s] .. first[joint, s + 1] are slab s's rows."""
    if done[joint, s]:
        return
    done[joint, s] = 1
    lo, hi = first[joint, s], first[joint, s + 1]
    if lo == hi:
        return  # no goal configuration has its lock value in this slab
    ja = 1 if joint == 0 else 0
    jb = 1 if joint == 2 else 2
    na, nb = count[ja], count[jb]
    free2 = np.empty((na, nb), np.uint8)
    any_free = False
    for a in range(na):
        for b in range(nb):
            if joint == 0:
                v = free[s, a, b]
            elif joint == 1:
                v = free[a, s, b]
            else:
                v = free[a, b, s]
            free2[a, b] = v
            any_free = any_free or v != 0
    if not any_free:
        return
    labels = np.empty((na, nb), np.int32)
    run_buf = np.empty((na * nb // 2 + na + 1, 3), np.int32)
    ncomp = label_slice(free2, wraps[ja], wraps[jb], labels, run_buf)
    ok = _slab_goal_ok(labels, ncomp, segs, lo, hi, na, nb, wraps[ja], wraps[jb], conservative, tol)
    bit = np.uint8(1 << joint)
    for a in range(na):
        for b in range(nb):
            l0 = labels[a, b]
            if l0 >= 0 and ok[l0]:
                if joint == 0:
                    rec[s, a, b] |= bit
                elif joint == 1:
                    rec[a, s, b] |= bit
                else:
                    rec[a, b, s] |= bit


@njit(cache=True)
def ft_lazy(i0, i1, i2, free, rec, done, count, wraps, segs, first, fp, conservative, tol):
    """Is box (i0, i1, i2) FT: free and recoverable for every failure-prone joint (fp: (3,)
    bool), computing the slabs it needs on first use."""
    if not free[i0, i1, i2]:
        return False
    for j in range(3):
        if not fp[j]:
            continue
        s = i0 if j == 0 else (i1 if j == 1 else i2)
        ensure_slab(free, rec, done, j, s, count, wraps, segs, first, conservative, tol)
        if not (rec[i0, i1, i2] >> j) & 1:
            return False
    return True


@njit(cache=True)
def materialize(free, rec, done, count, wraps, segs, first, fp, conservative, tol, out):
    """Every slab computed; out (uint8, free's shape) = the FT bits of every box."""
    for j in range(3):
        if fp[j]:
            for s in range(count[j]):
                ensure_slab(free, rec, done, j, s, count, wraps, segs, first, conservative, tol)
    mask = 0
    for j in range(3):
        if fp[j]:
            mask |= 1 << j
    n0, n1, n2 = free.shape
    for i0 in range(n0):
        for i1 in range(n1):
            for i2 in range(n2):
                out[i0, i1, i2] = 1 if (free[i0, i1, i2] and (rec[i0, i1, i2] & mask) == mask) else 0


@njit(cache=True)
def _point_ft_lazy(u, free, rec, done, count, wraps, segs, first, fp, conservative, tol, ptol):
    """`_point_in_ok_box` over the lazy FT bits."""
    lo = np.empty(3, np.int64)
    hi = np.empty(3, np.int64)
    for k in range(3):
        r = math.floor(u[k] + 0.5)
        if abs(u[k] - r) <= ptol:
            lo[k], hi[k] = r - 1, r
        else:
            lo[k] = math.floor(u[k])
            hi[k] = lo[k]
        if not wraps[k]:
            if u[k] < -ptol or u[k] > count[k] + ptol:
                return False
            lo[k] = max(lo[k], 0)
            hi[k] = min(hi[k], count[k] - 1)
    for i0 in range(lo[0], hi[0] + 1):
        for i1 in range(lo[1], hi[1] + 1):
            for i2 in range(lo[2], hi[2] + 1):
                j0 = i0 % count[0] if wraps[0] else i0
                j1 = i1 % count[1] if wraps[1] else i1
                j2 = i2 % count[2] if wraps[2] else i2
                if ft_lazy(j0, j1, j2, free, rec, done, count, wraps, segs, first, fp, conservative, tol):
                    return True
    return False


@njit(cache=True)
def segment_ok_lazy(ua, ub, free, rec, done, count, wraps, segs, first, fp, conservative, tol):
    """`segment_ok` over the lazy FT bits (grid coordinates)."""
    ts = [0.0, 1.0]
    for k in range(3):
        a, b = ua[k], ub[k]
        if b == a:
            continue
        lo, hi = min(a, b), max(a, b)
        for p in range(math.ceil(lo), math.floor(hi) + 1):
            t = (p - a) / (b - a)
            if 0.0 < t < 1.0:
                ts.append(t)
    tarr = np.sort(np.array(ts))
    u = np.empty(3)
    for k in range(3):
        u[k] = ua[k]
    if not _point_ft_lazy(u, free, rec, done, count, wraps, segs, first, fp, conservative, tol, 1e-9):
        return False
    for idx in range(tarr.size - 1):
        if tarr[idx + 1] - tarr[idx] <= 0.0:
            continue
        tm = 0.5 * (tarr[idx] + tarr[idx + 1])
        for k in range(3):
            u[k] = ua[k] + tm * (ub[k] - ua[k])
        if not _point_ft_lazy(u, free, rec, done, count, wraps, segs, first, fp, conservative, tol, 1e-9):
            return False
    return True


@njit(cache=True)
def astar_chain_lazy(free, rec, done, count, wraps, segs, first, fp, conservative, tol, starts, goals, targets,
                     mark, weight, max_expanded):
    """`astar_chain` over the lazy FT bits, testing FT when a box is taken from the queue (boxes
    enter it when merely free): only the slabs of the boxes the search expands are computed.
    A box that is not FT is dropped when taken, so the chain holds FT boxes only, and every FT
    box reachable from a start is still expanded eventually (complete). goals must be sorted.
    Returns (chain, boxes expanded); expanded = -1 when it gave up after max_expanded boxes
    (≤ 0: no limit) without an answer."""
    n0, n1, n2 = count[0], count[1], count[2]
    m = mark.ravel()
    m[:] = 0
    flat_free = free.ravel()
    heap = [(np.int64(0), np.int64(0), np.int64(0))]
    heap.pop()
    found = -1
    for s in starts:
        if not flat_free[s] or m[s] != 0:
            continue
        m[s] = _START
        i0 = s // (n1 * n2)
        i1 = (s // n2) % n1
        i2 = s % n2
        f = np.int64(weight * _heuristic(i0, i1, i2, targets, count, wraps))
        heapq.heappush(heap, (f, np.int64(0), np.int64(s)))
    expanded = 0
    while len(heap) > 0:
        f, g, b = heapq.heappop(heap)
        i0 = b // (n1 * n2)
        i1 = (b // n2) % n1
        i2 = b % n2
        if not ft_lazy(i0, i1, i2, free, rec, done, count, wraps, segs, first, fp, conservative, tol):
            continue
        k = np.searchsorted(goals, b)
        if k < goals.size and goals[k] == b:
            found = b
            break
        expanded += 1
        if max_expanded > 0 and expanded > max_expanded:
            return np.zeros(0, np.int64), -1
        for code in range(27):
            if code == 13:
                continue
            d0 = code // 9 - 1
            d1 = (code // 3) % 3 - 1
            d2 = code % 3 - 1
            j0 = _step(i0, d0, n0, wraps[0])
            j1 = _step(i1, d1, n1, wraps[1])
            j2 = _step(i2, d2, n2, wraps[2])
            if j0 < 0 or j1 < 0 or j2 < 0:
                continue
            nb = (j0 * n1 + j1) * n2 + j2
            if m[nb] != 0 or not flat_free[nb]:
                continue
            m[nb] = code + 1
            hn = _heuristic(j0, j1, j2, targets, count, wraps)
            heapq.heappush(heap, (np.int64(g + 1 + weight * hn), np.int64(g + 1), np.int64(nb)))
    if found < 0:
        return np.zeros(0, np.int64), expanded
    chain = [found]
    b = found
    while m[b] != _START:
        code = m[b] - 1
        d0 = code // 9 - 1
        d1 = (code // 3) % 3 - 1
        d2 = code % 3 - 1
        i0 = b // (n1 * n2)
        i1 = (b // n2) % n1
        i2 = b % n2
        b = ((_step(i0, -d0, n0, wraps[0]) * n1 + _step(i1, -d1, n1, wraps[1])) * n2
             + _step(i2, -d2, n2, wraps[2]))
        chain.append(b)
    out = np.empty(len(chain), np.int64)
    for k in range(len(chain)):
        out[k] = chain[len(chain) - 1 - k]
    return out, expanded


@njit(cache=True)
def ft_lazy_boxes(idx, free, rec, done, count, wraps, segs, first, fp, conservative, tol):
    """(N,) bool `ft_lazy` of box indices (N, 3); rows with a negative index are False."""
    out = np.zeros(idx.shape[0], np.bool_)
    for r in range(idx.shape[0]):
        if idx[r, 0] < 0 or idx[r, 1] < 0 or idx[r, 2] < 0:
            continue
        out[r] = ft_lazy(idx[r, 0], idx[r, 1], idx[r, 2], free, rec, done, count, wraps, segs, first, fp,
                         conservative, tol)
    return out


@njit(cache=True)
def points_ft_lazy(u, free, rec, done, count, wraps, segs, first, fp, conservative, tol):
    """(N,) bool: grid points u (N, 3) lie in some FT box (within 1e-9 grid units)."""
    out = np.zeros(u.shape[0], np.bool_)
    for r in range(u.shape[0]):
        out[r] = _point_ft_lazy(u[r], free, rec, done, count, wraps, segs, first, fp, conservative, tol, 1e-9)
    return out
