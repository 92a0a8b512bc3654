"""The ``risk`` threat model and the ``controls`` encoding compiled with numba: the same functions as
their numpy twins (:func:`.risk.evaluate_numpy`, :func:`.controls.evaluate_numpy`), tested against them
to 1e-9 relative.

What makes the risk check fast (about a microsecond per candidate at 48 samples, where the twin needs
tens): per candidate and threat, each cell of the time grid is first tested against the threat's sample
envelope (a centre moving linearly and a spread, one closest approach): farther than ``r + spread``, no
sample can hit in it; nearer than ``r - spread``, every sample does. Only the cells in between loop over
the samples, with the samples innermost and contiguous so the loop vectorises. The envelope test also
yields the depth term of the violation, so skipping cells changes no result.

The controls kernel runs the candidates innermost (the loops vectorise across candidates) and writes
UAV0's position at every second for the risk pass. :func:`finish` then adds the risk and wall terms in
one call where numpy took a dozen small ones per batch (about 40 % of a batch of 100 went to them here),
with numpy's rounding: no fast-math, and numpy's pairwise summation copied.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .kernel_numba import _DEG_TO_RAD, _FASTMATH, _TINY, _deviation, _sincos
from .kernel_numpy import GROUP, PRUNE_TOLERANCE_M, ROBUST

# Slots of the controls kernel's packed parameters (see controls.ControlsProblem).
(_X0, _Y0, _PSI0, _LEG, _STEP_S, _HOLD, _HALF, _CIRCLE_R, _CIRCLE_OFF, _TX, _TY, _TVX, _TVY, _RANGE,
 _SPEED, _MODE, _TAIL_CAP, _COS_PSI0, _SIN_PSI0, _COS_OFF, _SIN_OFF, _INV_AIR, _DETOUR) = range(23)


@njit(cache=True, nogil=True, boundscheck=False, error_model="numpy", fastmath=_FASTMATH)
def risk_pass(ux, uy, qx, qy, cx, cy, spread, radius, far2, gcx, gcy, gspread, target, prm, cells,
              counts_out, depth_out):  # pragma: no cover - compiled
    """Samples hit per threat ``(N, J)`` and the envelope depth summed over threats ``(N,)`` of UAV0's
    positions ``ux``, ``uy`` ``(N, >= cells + 1)`` at the grid instants, against the samples ``qx``,
    ``qy`` ``(J, >= cells + 1, S)`` (see :mod:`.risk`; :func:`.risk.combine` turns them into the
    probability and the violation, or :func:`finish` on the controls encoding's path, rounding alike)."""
    n = ux.shape[0]
    n_threats = qx.shape[0]
    n_samples = qx.shape[2]
    n_groups = gcx.shape[2]
    reach2 = prm[0] * prm[0]
    tol = PRUNE_TOLERANCE_M
    hit = np.zeros(n_samples, dtype=np.uint8)
    done = np.zeros(n_groups, dtype=np.uint8)  # every sample of the group already hit
    d2g = np.empty(cells + 1)
    for i in range(n):
        window = cells
        for g in range(cells + 1):
            ex = ux[i, g] - target[g, 0]
            ey = uy[i, g] - target[g, 1]
            if ex * ex + ey * ey <= reach2:
                window = g
                break
        depth = 0.0
        for j in range(n_threats):
            r = radius[j]
            r2 = r * r
            hit[:] = 0
            done[:] = 0
            every = False
            for g in range(window + 1):
                ex = ux[i, g] - cx[j, g]
                ey = uy[i, g] - cy[j, g]
                d2g[g] = ex * ex + ey * ey
            deepest = 0.0
            for k in range(window):
                # Both ends of the cell far from the centre: the whole cell is (far2 allows for the
                # motion within the cell), without the closest approach's division.
                if d2g[k] > far2[j, k] and d2g[k + 1] > far2[j, k]:
                    continue
                u0x, u0y, u1x, u1y = ux[i, k], uy[i, k], ux[i, k + 1], uy[i, k + 1]
                ax = u0x - cx[j, k]
                ay = u0y - cy[j, k]
                wx = u1x - cx[j, k + 1] - ax
                wy = u1y - cy[j, k + 1] - ay
                t = min(max(-(ax * wx + ay * wy) / max(wx * wx + wy * wy, _TINY), 0.0), 1.0)
                ex = ax + t * wx
                ey = ay + t * wy
                dc = math.sqrt(ex * ex + ey * ey)
                rho = spread[j, k]
                e = r + rho - dc
                if e < -tol:
                    continue  # no sample within r of UAV0 in this cell
                deepest = max(deepest, e)
                if every:
                    continue
                if dc + rho < r - tol:
                    every = True  # every sample within r
                    continue
                for grp in range(n_groups):
                    if done[grp]:
                        continue
                    rg = gspread[j, k, grp]
                    bx = u0x - gcx[j, k, grp]
                    by = u0y - gcy[j, k, grp]
                    vx = u1x - gcx[j, k + 1, grp] - bx
                    vy = u1y - gcy[j, k + 1, grp] - by
                    outer = r + rg + tol
                    if not _within(bx, by, vx, vy, outer * outer):
                        continue  # the group's envelope stays out of reach
                    lo = grp * GROUP
                    hi = min(lo + GROUP, n_samples)
                    inner = r - rg - tol
                    if inner > 0.0 and _within(bx, by, vx, vy, inner * inner):
                        hit[lo:hi] = 1  # every sample of the group within r
                        done[grp] = 1
                        continue
                    for s in range(lo, hi):
                        bx = u0x - qx[j, k, s]
                        by = u0y - qy[j, k, s]
                        vx = u1x - qx[j, k + 1, s] - bx
                        vy = u1y - qy[j, k + 1, s] - by
                        hit[s] |= _within(bx, by, vx, vy, r2)
            depth += deepest / r
            count = n_samples
            if not every:
                count = 0
                for s in range(n_samples):
                    count += hit[s]
            counts_out[i, j] = count
        depth_out[i] = depth


@njit(inline="always", fastmath=_FASTMATH)
def _within(bx, by, vx, vy, r2):  # pragma: no cover - compiled
    # Whether |b + tau v| <= R for some tau in [0, 1], without a division (so the loop vectorises):
    # at an end, or at the interior closest point, whose squared distance times |v|^2 is
    # |b|^2 |v|^2 - (b.v)^2.
    bb = bx * bx + by * by
    ex = bx + vx
    ey = by + vy
    vv = vx * vx + vy * vy
    bv = bx * vx + by * vy
    # bitwise, not short-circuit: no branch in the loop, so it vectorises
    inner = (bv < 0.0) & (-bv < vv) & (bb * vv - bv * bv <= r2 * vv)
    return np.uint8((bb <= r2) | (ex * ex + ey * ey <= r2) | inner)


@njit(cache=True, nogil=True, boundscheck=False, error_model="numpy", fastmath=_FASTMATH)
def polyline_grid(px, py, speed, step, cells, ux, uy):  # pragma: no cover - compiled
    """UAV0's positions at the grid instants along polylines ``px``, ``py`` ``(N, K)`` (as
    :func:`.risk.polyline_grid`)."""
    n, npts = px.shape
    for i in range(n):
        seg = 0
        start_arc = 0.0
        dx = px[i, 1] - px[i, 0]
        dy = py[i, 1] - py[i, 0]
        length = math.sqrt(dx * dx + dy * dy)
        for g in range(cells + 1):
            arc = speed * step * g
            while seg < npts - 2 and start_arc + length <= arc:
                start_arc += length
                seg += 1
                dx = px[i, seg + 1] - px[i, seg]
                dy = py[i, seg + 1] - py[i, seg]
                length = math.sqrt(dx * dx + dy * dy)
            f = (arc - start_arc) / (length if length > 0.0 else 1.0)
            ux[i, g] = px[i, seg] + f * dx
            uy[i, g] = py[i, seg] + f * dy


@njit(inline="always", fastmath=_FASTMATH)
def _intercept(dx, dy, tvx, tvy, speed, reach):  # pragma: no cover - compiled
    # Smallest tau >= 0 with |d + u tau| = v tau + R, else inf (see controls.intercept).
    c = dx * dx + dy * dy - reach * reach
    if c <= 0.0:
        return 0.0
    a = tvx * tvx + tvy * tvy - speed * speed
    b = 2.0 * (dx * tvx + dy * tvy) - 2.0 * speed * reach
    best = math.inf
    if abs(a) < 1e-12:
        if b < 0.0:
            best = -c / b
    else:
        disc = b * b - 4.0 * a * c
        if disc >= 0.0:
            sq = math.sqrt(disc)
            r1 = (-b - sq) / (2.0 * a)
            r2 = (-b + sq) / (2.0 * a)
            if r1 >= 0.0:
                best = r1
            if r2 >= 0.0 and r2 < best:
                best = r2
    return best


@njit(inline="always", fastmath=_FASTMATH)
def _fold_with_sign(x, half):  # pragma: no cover - compiled
    # controls.fold_with_sign of one coordinate
    y = (x + half) % (4.0 * half)
    if y <= 2.0 * half:
        return y - half, 1.0
    return 3.0 * half - y, -1.0


@njit(fastmath=_FASTMATH)
def _tail_detour(ex, ey, mx, my, flight_s, threats, vel, end, half, speed):  # pragma: no cover - compiled
    # controls.tail_detour_m of one candidate
    cx, _ = _fold_with_sign(mx, half)
    cy, _ = _fold_with_sign(my, half)
    dx = cx - ex
    dy = cy - ey
    dist = math.sqrt(dx * dx + dy * dy)
    if not dist > 0.0:
        return 0.0
    dirx = speed * dx / dist
    diry = speed * dy / dist
    extra = 0.0
    for j in range(threats.shape[0]):
        r = threats[j, 2]
        tx, tsx = _fold_with_sign(threats[j, 0] + vel[j, 0] * end, half)
        ty, tsy = _fold_with_sign(threats[j, 1] + vel[j, 1] * end, half)
        ax = ex - tx
        ay = ey - ty
        wx = dirx - tsx * vel[j, 0]
        wy = diry - tsy * vel[j, 1]
        f = min(max(-(ax * wx + ay * wy) / max(wx * wx + wy * wy, _TINY), 0.0), flight_s)
        fx = ax + f * wx
        fy = ay + f * wy
        h = math.sqrt(fx * fx + fy * fy)
        if h < r:
            a = math.sqrt(r * r - h * h)
            d = r - h
            extra += 2.0 * (math.sqrt(a * a + d * d) - a)
    return extra


@njit(cache=True, nogil=True, boundscheck=False, error_model="numpy", fastmath=_FASTMATH)
def controls_cost(Y, threats, vel, dev, target, images, prm, ux, uy, out):  # pragma: no cover - compiled
    """Objective (seconds until the target is in range) and violation of turn commands ``Y`` ``(N, m)``
    (degrees per time step) into ``out`` ``(2, N)``; writes UAV0's positions at every time step into
    ``ux``, ``uy`` ``(N, >= legs + 1)``. ``target`` ``(legs + 1, 2)``: the target's prediction at every
    step; ``images`` ``(K, 4)``: the mirror images of the plan's end that bound the time beyond it (see
    :mod:`.controls`). ``mode`` < 0 checks no threat (the risk pass does)."""
    n, m = Y.shape
    hold = int(prm[_HOLD])
    legs = m * hold
    leg = prm[_LEG]
    step = prm[_STEP_S]
    half = prm[_HALF]
    inv_air = prm[_INV_AIR]  # over the airspace scale (see .controls)
    rc = prm[_CIRCLE_R]
    co = prm[_COS_OFF]  # computed by the caller: libm's cos and sin differ by CPU
    so = prm[_SIN_OFF]
    tx, ty, tvx, tvy = prm[_TX], prm[_TY], prm[_TVX], prm[_TVY]  # unfolded, at the plan's end
    reach = prm[_RANGE]
    reach2 = reach * reach
    speed = prm[_SPEED]
    mode = int(prm[_MODE])
    n_threats = threats.shape[0]
    work = np.empty((11, n))
    c, s, x, y, xa, ya, cu, su, viol, found, counted = (work[0], work[1], work[2], work[3], work[4],
                                                        work[5], work[6], work[7], work[8], work[9],
                                                        work[10])
    c[:] = prm[_COS_PSI0]
    s[:] = prm[_SIN_PSI0]
    x[:] = prm[_X0]
    y[:] = prm[_Y0]
    viol[:] = 0.0
    found[:] = math.inf
    counted[:] = 1.0
    for i in range(n):
        ux[i, 0] = prm[_X0]
        uy[i, 0] = prm[_Y0]
        ex = prm[_X0] - target[0, 0]
        ey = prm[_Y0] - target[0, 1]
        if ex * ex + ey * ey <= reach2:
            found[i] = 0.0
            counted[i] = 0.0
    for k in range(m):
        for i in range(n):
            su[i], cu[i] = _sincos(Y[i, k] * _DEG_TO_RAD)
        for h in range(hold):
            lg = k * hold + h
            ta = lg * step
            tb = ta + step
            for i in range(n):
                cn = c[i] * cu[i] - s[i] * su[i]
                sn = s[i] * cu[i] + c[i] * su[i]
                c[i] = cn
                s[i] = sn
                xa[i] = x[i]
                ya[i] = y[i]
                x[i] = xa[i] + leg * cn
                y[i] = ya[i] + leg * sn
                ox = max(abs(x[i]) - half, 0.0)
                oy = max(abs(y[i]) - half, 0.0)
                lx = x[i] + rc * (cn * co - sn * so)
                ly = y[i] + rc * (sn * co + cn * so)
                rx = x[i] + rc * (cn * co + sn * so)
                ry = y[i] + rc * (sn * co - cn * so)
                el = max(abs(lx) + rc - half, 0.0) + max(abs(ly) + rc - half, 0.0)
                er = max(abs(rx) + rc - half, 0.0) + max(abs(ry) + rc - half, 0.0)
                viol[i] += (math.sqrt(ox * ox + oy * oy) + min(el, er)) * inv_air
            for i in range(n):
                ux[i, lg + 1] = x[i]
                uy[i, lg + 1] = y[i]
            # the target's prediction within range along the leg (the objective): the first root of
            # |a + tau w| = R on [0, 1], written with selects so that the loop vectorises
            pax, pay, pbx, pby = target[lg, 0], target[lg, 1], target[lg + 1, 0], target[lg + 1, 1]
            for i in range(n):
                ax = xa[i] - pax
                ay = ya[i] - pay
                wx = x[i] - pbx - ax
                wy = y[i] - pby - ay
                aa = ax * ax + ay * ay
                ww = wx * wx + wy * wy
                aw = ax * wx + ay * wy
                disc = aw * aw - ww * (aa - reach2)
                tau = (-aw - math.sqrt(max(disc, 0.0))) / (ww if ww > 0.0 else 1.0)
                ok = (ww > 0.0) & (disc >= 0.0) & (aw < 0.0) & (tau <= 1.0)
                when = ta if aa <= reach2 else (ta + tau * step if ok else math.inf)
                found[i] = found[i] if found[i] < math.inf else when
            if mode >= 0:
                for j in range(n_threats):
                    cx0 = threats[j, 0]
                    cy0 = threats[j, 1]
                    r = threats[j, 2]
                    vx = vel[j, 0]
                    vy = vel[j, 1]
                    grow = _deviation(dev, j, tb) if mode == ROBUST else 0.0
                    for i in range(n):
                        ax = xa[i] - (cx0 + vx * ta)
                        ay = ya[i] - (cy0 + vy * ta)
                        wx = x[i] - (cx0 + vx * tb) - ax
                        wy = y[i] - (cy0 + vy * tb) - ay
                        t = min(max(-(ax * wx + ay * wy) / max(wx * wx + wy * wy, _TINY), 0.0), 1.0)
                        fx = ax + t * wx
                        fy = ay + t * wy
                        d = math.sqrt(fx * fx + fy * fy) - grow
                        viol[i] += counted[i] * (max((r - d) / r, _TINY) if d <= r else 0.0)
            for i in range(n):
                # in range at the whole step ending the leg: the mission would end there, so later
                # legs are not checked against the threats
                ex = x[i] - pbx
                ey = y[i] - pby
                counted[i] = counted[i] if ex * ex + ey * ey > reach2 else 0.0
    end = legs * step
    cap = prm[_TAIL_CAP]
    detour = prm[_DETOUR]  # the weight over the speed: seconds per metre of detour
    for i in range(n):
        if found[i] == math.inf:
            best = cap
            met = False
            for k in range(images.shape[0]):
                hx = images[k, 0] + images[k, 1] * x[i]
                hy = images[k, 2] + images[k, 3] * y[i]
                tau = _intercept(tx - hx, ty - hy, tvx, tvy, speed, reach)
                met = met or tau < best
                best = min(best, tau)
            found[i] = end + best
            if detour > 0.0 and met:
                found[i] += detour * _tail_detour(x[i], y[i], tx + tvx * best, ty + tvy * best, best, threats,
                                                  vel, end, half, speed)
        out[0, i] = found[i]
        out[1, i] = viol[i]
    # positions past the commands (a risk horizon longer than them): straight on
    for g in range(legs + 1, ux.shape[1]):
        for i in range(n):
            x[i] += leg * c[i]
            y[i] += leg * s[i]
            ux[i, g] = x[i]
            uy[i, g] = y[i]


# No fast-math here: these lines must round exactly as numpy's risk.combine and controls.wall_cost do
# (numpy divides exactly and sums pairwise), so that the compiled path flies the same missions.
@njit(cache=True, nogil=True, boundscheck=False, error_model="numpy")
def finish(out, counts, depth, n_samples, bound, risk_weight, ux, uy, legs, half, clearance, wall_weight,
           prob):  # pragma: no cover - compiled
    """Add the risk and wall terms to the controls kernel's ``out`` ``(2, N)`` (objective, violation) in
    place, and write the hit probability into ``prob`` ``(N,)``: the same arithmetic, in the same order,
    as :func:`.risk.combine` on ``counts`` ``(N, J)`` and ``depth`` ``(N,)`` (skipped when J = 0) and
    :func:`.controls.wall_cost` on the positions ``ux``, ``uy`` at steps 1..legs (skipped when
    ``wall_weight`` is 0). One call instead of a dozen small numpy ones per batch."""
    n = out.shape[1]
    n_threats = counts.shape[1]
    ns = float(n_samples)
    s2 = np.empty(legs)
    for i in range(n):
        objective = out[0, i]
        if n_threats:
            q = 1.0
            for j in range(n_threats):
                q = q * (1.0 - counts[i, j] / ns)
            p = 1.0 - q
            prob[i] = p
            out[1, i] = out[1, i] + (((p - bound) + depth[i]) if p > bound else 0.0)
            if risk_weight:
                objective = objective + risk_weight * p
        if wall_weight:
            for k in range(legs):
                d = half - max(abs(ux[i, k + 1]), abs(uy[i, k + 1]))
                s = min(max(1.0 - d / clearance, 0.0), 1.0)
                s2[k] = s * s
            objective = objective + wall_weight * ((0.0 + _pairwise_sum(s2, 0, legs)) / legs)
        out[0, i] = objective


@njit(cache=True, nogil=True, boundscheck=False, error_model="numpy")
def _pairwise_sum(a, lo, n):  # pragma: no cover - compiled
    # numpy's pairwise summation (umath loops, pairwise_sum): eight partial sums up to 128 terms, and
    # beyond that the sum of two halves (the first a multiple of 8 long); the grouping decides the last
    # bits, so it is copied exactly. numpy recurses; this walks the same tree with a stack, because numba
    # segfaults loading a cached recursive function.
    if n <= 128:
        return _block_sum(a, lo, n)
    start = np.empty(64, dtype=np.int64)
    size = np.empty(64, dtype=np.int64)
    state = np.zeros(64, dtype=np.int64)  # 0: split me, 1: my left half is summed
    left = np.empty(64)
    start[0], size[0], state[0] = lo, n, 0
    top = 0
    value = 0.0
    while True:
        if state[top] == 0 and size[top] > 128:
            half = size[top] // 2
            half -= half % 8
            state[top] = 1
            top += 1
            start[top], size[top], state[top] = start[top - 1], half, 0
            continue
        if state[top] == 0:
            value = _block_sum(a, start[top], size[top])
        top -= 1
        # hand the value up: a left half waits for its right one, a right half completes its parent
        while top >= 0 and state[top] == 2:
            value = left[top] + value
            top -= 1
        if top < 0:
            return value
        half = size[top] // 2
        half -= half % 8
        left[top] = value
        state[top] = 2
        top += 1
        start[top], size[top], state[top] = start[top - 1] + half, size[top - 1] - half, 0


@njit(inline="always")
def _block_sum(a, lo, n):  # pragma: no cover - compiled
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    while i < n - (n % 8):
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res
