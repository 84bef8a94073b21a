"""Independent reference for ridesweep's summary on the roads beyond the published model: the
obstacles (step, ramp, bump, rectangular and cosine pothole), a measured profile, the
moving-average tyre envelope, the contact model "always" and a vehicle other than the GAZ-66.
The 7-DOF model of MODEL.md in its force form (sections 2-4), integrated with SciPy's DOP853
at tight tolerances (rtol 1e-12), contact switches located as events of solve_ivp
(Rbar_j = 0), road kinks (the envelope's too, shifted by +-L/2) as segment ends; the road is
evaluated just inside its segment, so that every segment sees the one-sided road of its own
interior where the height jumps (a step, a rectangular pothole); the envelope is the closed
form of the mean of the profile (its antiderivative); the static load is the one on the level
road (MODEL.md 5). Derived from reference.py, which covers the sine and pulse roads.

Writes its study files (JSON) and the measured profile (CSV) into WORK_DIR, runs
`RIDESWEEP_BINARY run STUDY --out DIR --threads 2 --quiet --force` for each and compares
the summary with the reference: T_LC, lift-offs, longest flight and first lift-off per wheel,
the contact fraction, the peak road reaction, the static load, the RMS, maximum and minimum
dynamic tyre load, dlc and the peak load ratio, the suspension strokes' extremes, the body's
peak and RMS vertical acceleration, pitch and roll. Prints the worst difference per column
and exits 1 when one is outside its tolerance (TOL below: about 5-10 times the worst
differences that an independent check of 29 such cases found) or a lift-off count differs.

Usage: obstacles.py RIDESWEEP_BINARY WORK_DIR
"""

import csv
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.dataset as ds
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

# The model's constants and parameters are reference.py's (this directory): the GAZ-66 of
# MODEL.md section 6, the other truck (every parameter changed), the per-wheel parameters.
from reference import G, OTHER_TRUCK, Vehicle

# Tolerances per column family (see tolerance()): times [s] (T_LC, the longest flight, the first
# lift-off; the contact fraction is 1 - T_LC / t_max, so TOL["time"] / t_max); road reactions
# [fraction of the wheel's static load; the same, absolute, for the ratios dlc_j and
# peak_load_ratio_j]; strokes [m]; the body's acceleration, peak and RMS [relative]; pitch and
# roll [rad]. Lift-off counts must be equal. The reference's own values move by less than 3e-4
# of these at rtol 1e-10 (max_step 2e-3 s), by less than 1e-6 at 4x finer sampling.
TOL = {
    "time": 1e-6,
    "load": 1e-4,
    "stroke": 1e-6,
    "accel": 1e-4,
    "angle": 1e-8,
}
# Sampling step of the dense output [s] before the local refinement of the extrema, how many of
# the largest sampled local maxima of each quantity are refined, and the Gauss-Legendre nodes
# per DOP853 step for the integrals of the squared dynamic load and acceleration.
SAMPLE_S = 2e-4
REFINE = 6
GL_NODES = 8
EPS_T = 1e-12      # the road's time is clamped this far inside its segment [s]
SIGN_TOL_S = 1e-9  # a wheel switched this recently is not switched back by another's root [s]
MERGE_T = 1e-13    # road kinks closer than this are one stop [s]
RTOL, ATOL, MAX_STEP = 1e-12, 1e-13, 1e-3


# Road profiles of x [m]: eval(x) -> (z, dz/dx), right-hand limits at kinks; F(x) the
# antiderivative from -inf (for the envelope); kinks() the x of the kinks.

def _arr(x):
    return np.asarray(x, dtype=float)


def _out(z, dz):
    if np.ndim(z) == 0:
        return float(z), float(dz)
    return z, dz


class Zero:
    def eval(self, x):
        x = _arr(x)
        return _out(np.zeros_like(x), np.zeros_like(x))

    def F(self, x):
        return np.zeros_like(_arr(x))

    def kinks(self):
        return []


class CosPulse:
    """Bump (height h) or cosine pothole (h = -depth): h/2 (1 - cos(2 pi u / L)) on [0, L]."""

    def __init__(self, h, L, x0):
        self.h, self.L, self.x0 = h, L, x0

    def eval(self, x):
        u = _arr(x) - self.x0
        k = 2 * math.pi / self.L
        on = (u >= 0) & (u < self.L)
        return _out(np.where(on, 0.5 * self.h * (1 - np.cos(k * u)), 0.0),
                    np.where(on, 0.5 * self.h * k * np.sin(k * u), 0.0))

    def F(self, x):
        u = np.clip(_arr(x) - self.x0, 0.0, self.L)
        k = 2 * math.pi / self.L
        return 0.5 * self.h * (u - np.sin(k * u) / k)

    def kinks(self):
        return [self.x0, self.x0 + self.L] if self.h != 0 else []


class Step:
    def __init__(self, h, x0):
        self.h, self.x0 = h, x0

    def eval(self, x):
        u = _arr(x) - self.x0
        return _out(np.where(u >= 0, self.h, 0.0), np.zeros_like(u))

    def F(self, x):
        return self.h * np.maximum(_arr(x) - self.x0, 0.0)

    def kinks(self):
        return [self.x0] if self.h != 0 else []


class Ramp:
    def __init__(self, h, L, x0):
        self.h, self.L, self.x0 = h, L, x0

    def eval(self, x):
        u = _arr(x) - self.x0
        z = np.where(u < 0, 0.0, np.where(u < self.L, self.h * u / self.L, self.h))
        dz = np.where((u >= 0) & (u < self.L), self.h / self.L, 0.0)
        return _out(z, dz)

    def F(self, x):
        u = _arr(x) - self.x0
        uc = np.clip(u, 0.0, self.L)
        return self.h * uc ** 2 / (2 * self.L) + self.h * np.maximum(u - self.L, 0.0)

    def kinks(self):
        return [self.x0, self.x0 + self.L] if self.h != 0 else []


class RectPothole:
    def __init__(self, d, L, x0):
        self.d, self.L, self.x0 = d, L, x0

    def eval(self, x):
        u = _arr(x) - self.x0
        return _out(np.where((u >= 0) & (u < self.L), -self.d, 0.0), np.zeros_like(u))

    def F(self, x):
        return -self.d * np.clip(_arr(x) - self.x0, 0.0, self.L)

    def kinks(self):
        return [self.x0, self.x0 + self.L] if self.d != 0 else []


class Measured:
    """Linear between the samples; 0 before the first, the last height after the last."""

    def __init__(self, xs, zs):
        self.xs, self.zs = np.asarray(xs, float), np.asarray(zs, float)
        self.slopes = np.diff(self.zs) / np.diff(self.xs)
        self.cum = np.concatenate([[0.0], np.cumsum(0.5 * (self.zs[1:] + self.zs[:-1])
                                                     * np.diff(self.xs))])

    def eval(self, x):
        x = _arr(x)
        xs, zs = self.xs, self.zs
        i = np.clip(np.searchsorted(xs, x, side="right") - 1, 0, len(xs) - 2)
        z = zs[i] + self.slopes[i] * (x - xs[i])
        dz = self.slopes[i]
        z = np.where(x < xs[0], 0.0, np.where(x >= xs[-1], zs[-1], z))
        dz = np.where((x < xs[0]) | (x >= xs[-1]), 0.0, dz)
        return _out(z, dz)

    def F(self, x):
        x = _arr(x)
        xs, zs = self.xs, self.zs
        i = np.clip(np.searchsorted(xs, x, side="right") - 1, 0, len(xs) - 2)
        t = x - xs[i]
        inner = self.cum[i] + zs[i] * t + 0.5 * self.slopes[i] * t ** 2
        return np.where(x < xs[0], 0.0,
                        np.where(x >= xs[-1], self.cum[-1] + zs[-1] * (x - xs[-1]), inner))

    def kinks(self):
        return list(self.xs)


class Envelope:
    """Moving average of `inner` over [x - L/2, x + L/2] (README, "Tyre envelope")."""

    def __init__(self, inner, L):
        self.inner, self.L, self.h = inner, L, L / 2

    def eval(self, x):
        x = _arr(x)
        z = (self.inner.F(x + self.h) - self.inner.F(x - self.h)) / self.L
        dz = (_arr(self.inner.eval(x + self.h)[0])
              - _arr(self.inner.eval(x - self.h)[0])) / self.L
        return _out(z, dz)

    def kinks(self):
        return sorted({k + s for k in self.inner.kinks() for s in (-self.h, self.h)})


def build_track(spec, v):
    kind = spec["kind"]
    x0 = float(spec["start_m"]) if "start_m" in spec else v * float(spec.get("start_s", 0.0))
    if kind == "bump":
        return CosPulse(spec["height_m"], spec["length_m"], x0)
    if kind == "step":
        return Step(spec["height_m"], x0)
    if kind == "ramp":
        return Ramp(spec["height_m"], spec["length_m"], x0)
    if kind == "pothole":
        if spec.get("shape", "rectangular") == "rectangular":
            return RectPothole(spec["depth_m"], spec["length_m"], x0)
        return CosPulse(-spec["depth_m"], spec["length_m"], x0)
    raise ValueError(f"road kind {kind} not in this reference")


def build_road(road, v, base_dir):
    """Left and right track profiles of a study's `road` (top-level keys, left/right override)."""
    if road["kind"] == "measured":
        assert "start_s" not in road and "start_m" not in road
        assert road.get("interpolation", "linear") == "linear"
        with open(base_dir / road["file"], newline="") as f:
            rows = list(csv.reader(line for line in f if not line.startswith("#")))
        hdr = rows[0]
        data = np.array([[float(c) for c in r] for r in rows[1:]])
        xs = data[:, hdr.index("x_m")]
        return (Measured(xs, data[:, hdr.index("z_left_m")]),
                Measured(xs, data[:, hdr.index("z_right_m")]))
    out = []
    for side in ("left", "right"):
        spec = {k: val for k, val in road.items() if k not in ("left", "right")}
        spec.update(road.get(side, {}))
        out.append(build_track(spec, v))
    return tuple(out)


class Result:
    """The SciPy solution: flights per wheel, the static state, and the dense trajectory as
    segments (t0, t1, OdeSolution, contact state, road interval) between road kinks and
    contact switches."""

    def __init__(self, veh, tracks, off, v, t_max, always):
        self.veh, self.tracks, self.off, self.v, self.t_max = veh, tracks, off, v, t_max
        self.always = always
        self.q0 = self.flights = self.segments = self.rs = None

    def road(self, t, j):
        z, dz = self.tracks[j].eval(self.v * t - self.off[j])
        return z, self.v * dz

    def rbar(self, t, y, j):
        """Tyre test quantity Rbar_j (MODEL.md 3); `t`, `y` one instant or arrays of them."""
        veh = self.veh
        _, _, tyre = veh.points(y[:7])
        _, _, tyre_d = veh.points(y[7:])
        z, zd = self.road(t, j)
        return veh.kl[j] * (z - tyre[j]) + veh.cl[j] * (zd - tyre_d[j])

    def accel(self, y):
        ft, _ = self.veh.suspension(y)
        return (ft[0] + ft[1] + ft[2] + ft[3] - self.veh.mb * G) / self.veh.mb

    def quantities(self, t, tr, y, s):
        """The quantities whose maxima the summary reports, at instants `t` (array) with states
        `y` (14 x len(t)) in contact state `s`; `tr` the instants clamped into the segment's
        road interval, for the road."""
        ft, stroke = self.veh.suspension(y)
        out = {}
        rs = self.rs
        for j in range(4):
            rb = self.rbar(tr, y, j)
            if self.always:
                r = rb
            else:
                r = np.maximum(rb, 0.0) if s[j] else np.zeros_like(t)
            out[f"r_{j}"] = r
            out[f"dmin_{j}"] = -(r - rs[j])
            out[f"stroke+_{j}"] = stroke[j]
            out[f"stroke-_{j}"] = -stroke[j]
        out["accel"] = np.abs(self.accel(y))
        out["pitch"] = np.abs(y[1])
        out["roll"] = np.abs(y[2])
        return out

    def r_static(self):
        # On the level road (MODEL.md 5: road heights and velocities zero at t = 0), also
        # when an obstacle starts at x = 0.
        veh = self.veh
        _, _, tyre = veh.points(self.q0)
        return [float(-veh.kl[j] * tyre[j]) for j in range(4)]

    def metrics(self):
        """The summary's columns from the dense trajectory: the extrema from samples every
        SAMPLE_S (denser in a segment's first and last interval) refined by a bounded local
        search, the segments' ends with the road of their own interior; the RMS values by
        Gauss-Legendre quadrature per DOP853 step."""
        best, candidates = {}, {}
        sq = [0.0] * 4
        sqa = 0.0
        self.rs = rs = self.r_static()
        x, w = np.polynomial.legendre.leggauss(GL_NODES)

        def clamper(ka, kb):
            if kb - ka > 2 * EPS_T:
                return lambda tt: np.clip(tt, ka + EPS_T, kb - EPS_T)
            return lambda tt: np.full_like(np.asarray(tt, float), 0.5 * (ka + kb))

        for k, (a, b, sol, s, ka, kb) in enumerate(self.segments):
            clamp = clamper(ka, kb)
            for te in (a, b):
                tt = np.array([te])
                for key, val in self.quantities(tt, clamp(tt), sol(te)[:, None], s).items():
                    best[key] = max(best.get(key, -np.inf), float(val[0]))
            n = max(int(math.ceil((b - a) / SAMPLE_S)), 4) + 1
            tt = np.linspace(a, b, n)
            # Denser in the first and last sample interval (fast transients after a kink or a
            # switch peak there, with no sampled local maximum otherwise).
            tt = np.unique(np.concatenate([tt, np.linspace(tt[0], tt[1], 41),
                                           np.linspace(tt[-2], tt[-1], 41)]))
            for key, val in self.quantities(tt, clamp(tt), sol(tt), s).items():
                inner = np.nonzero((val[1:-1] >= val[:-2]) & (val[1:-1] >= val[2:]))[0] + 1
                for i in inner:
                    candidates.setdefault(key, []).append((float(val[i]), k, tt[i - 1], tt[i + 1]))
            # ∫ (R_j - R_j,static)^2 dt and ∫ (z_B'')^2 dt over the segment.
            steps = np.clip(np.asarray(sol.ts), a, b)
            lo, hi = steps[:-1], steps[1:]
            nodes = (0.5 * (hi - lo)[:, None] * (x[None, :] + 1) + lo[:, None]).ravel()
            weights = (0.5 * (hi - lo)[:, None] * w[None, :]).ravel()
            yn = sol(nodes)
            q = self.quantities(nodes, clamp(nodes), yn, s)
            for j in range(4):
                sq[j] += float(np.sum(weights * (q[f"r_{j}"] - rs[j]) ** 2))
            sqa += float(np.sum(weights * self.accel(yn) ** 2))
        # Refine the largest sampled local maxima of each quantity.
        for key, cands in candidates.items():
            for _, k, lo, hi in sorted(cands, reverse=True)[:REFINE]:
                a, b, sol, s, ka, kb = self.segments[k]
                clamp = clamper(ka, kb)

                def f(t):
                    tt = np.array([t])
                    return -float(self.quantities(tt, clamp(tt), sol(t)[:, None], s)[key][0])

                res = minimize_scalar(f, bounds=(lo, hi), method="bounded",
                                      options={"xatol": 1e-13})
                best[key] = max(best[key], -res.fun, -f(lo), -f(hi))
        m = {}
        tlc, nlo = self.t_lc()
        for j in range(4):
            fl = self.flights[j]
            m[f"t_lc_{j + 1}_s"] = tlc[j]
            m[f"lift_offs_{j + 1}"] = nlo[j]
            m[f"longest_flight_{j + 1}_s"] = max([b - a for a, b in fl], default=0.0)
            m[f"first_lift_off_{j + 1}_s"] = fl[0][0] if fl else float("nan")
            m[f"contact_fraction_{j + 1}"] = 1.0 - tlc[j] / self.t_max
            m[f"r_max_{j + 1}_n"] = best[f"r_{j}"]
            m[f"static_load_{j + 1}_n"] = rs[j]
            # sqrt((1/t_max) ∫_0^t_max (R_Dj - R_Dj,static)^2 dt), R_Dj = 0 in flight.
            m[f"dyn_load_rms_{j + 1}_n"] = math.sqrt(sq[j] / self.t_max)
            m[f"dyn_load_max_{j + 1}_n"] = best[f"r_{j}"] - rs[j]
            m[f"dyn_load_min_{j + 1}_n"] = -best[f"dmin_{j}"]
            m[f"dlc_{j + 1}"] = m[f"dyn_load_rms_{j + 1}_n"] / rs[j]
            m[f"peak_load_ratio_{j + 1}"] = m[f"r_max_{j + 1}_n"] / rs[j]
            m[f"stroke_max_{j + 1}_m"] = best[f"stroke+_{j}"]
            m[f"stroke_min_{j + 1}_m"] = -best[f"stroke-_{j}"]
        m["body_accel_peak_m_per_s2"] = best["accel"]
        m["body_accel_rms_m_per_s2"] = math.sqrt(sqa / self.t_max)
        m["body_pitch_peak_rad"] = best["pitch"]
        m["body_roll_peak_rad"] = best["roll"]
        return {k: x if isinstance(x, int) else float(x) for k, x in m.items()}

    def t_lc(self):
        return [sum(b - a for a, b in f) for f in self.flights], [len(f) for f in self.flights]

    def events(self):
        return sum(2 * len(f) for f in self.flights)


def simulate(veh, left, right, v, t_max, always=False):
    tracks = [left, right, left, right]
    off = [0.0, 0.0, veh.da, veh.da]
    res = Result(veh, tracks, off, v, t_max, always)
    rbar = res.rbar
    mb, mc1, mc2, jby, jbx, jc1, jc2 = veh.mb, veh.mc1, veh.mc2, veh.jby, veh.jbx, veh.jc1, veh.jc2
    a1, a2, b, c = veh.a1, veh.a2, veh.b, veh.c

    def rhs(t, tr, y, s):
        ft, _ = veh.suspension(y)
        rd = [s[j] * rbar(tr, y, j) for j in range(4)]
        qdd = [
            (ft[0] + ft[1] + ft[2] + ft[3] - mb * G) / mb,
            (a1 * (ft[0] + ft[1]) - a2 * (ft[2] + ft[3])) / jby,
            (c * (ft[0] - ft[1] + ft[2] - ft[3])) / jbx,
            (-(ft[0] + ft[1]) + rd[0] + rd[1] - mc1 * G) / mc1,
            (-c * (ft[0] - ft[1]) + b * (rd[0] - rd[1])) / jc1,
            (-(ft[2] + ft[3]) + rd[2] + rd[3] - mc2 * G) / mc2,
            (-c * (ft[2] - ft[3]) + b * (rd[2] - rd[3])) / jc2,
        ]
        return np.concatenate([y[7:], qdd])

    # Static equilibrium on the level road (MODEL.md 5), through the force form.
    res.tracks = [Zero()] * 4

    def static_residual(q):
        return rhs(0.0, 0.0, np.concatenate([q, np.zeros(7)]), [1, 1, 1, 1])[7:]

    base = static_residual(np.zeros(7))
    jac = np.zeros((7, 7))
    for i in range(7):
        e = np.zeros(7)
        e[i] = 1e-3
        jac[:, i] = (static_residual(e) - base) / 1e-3
    q0 = np.linalg.solve(jac, -base)
    q0 = q0 - np.linalg.solve(jac, static_residual(q0))
    res.tracks = tracks
    y = np.concatenate([q0, np.zeros(7)])

    raw = sorted((xk + off[j]) / v for j in range(4) for xk in tracks[j].kinks())
    kinks = []
    for t in (t for t in raw if 0 < t < t_max):
        if not kinks or t - kinks[-1] > MERGE_T:
            kinks.append(t)
    stops = kinks + [t_max]
    s = [1, 1, 1, 1]          # contact state of the dynamics
    pos = [1, 1, 1, 1]        # sign state of Rbar (>= 0); s == pos unless contact is "always"
    t = 0.0
    flights = [[] for _ in range(4)]
    segments = []
    up = [None] * 4
    last = [-1.0] * 4

    def switch(j, t_now):
        last[j] = t_now
        if pos[j]:
            up[j] = t_now
        else:
            flights[j].append((up[j], t_now))
            up[j] = None
        pos[j] = 1 - pos[j]
        if not always:
            s[j] = pos[j]

    for t_stop in stops:
        # The road right after the stop (a kink) t: the sign of Rbar's right-hand limit.
        for j in range(4):
            r = rbar(min(t + EPS_T, 0.5 * (t + t_stop)), y, j)
            if (pos[j] and r < 0) or (not pos[j] and r >= 0):
                switch(j, t)
        t_kink = t   # the road interval of this stop is [t_kink, t_stop]: clamp to it only

        def clamp(tt, a_=t_kink, b_=t_stop):
            if b_ - a_ > 2 * EPS_T:
                return min(max(tt, a_ + EPS_T), b_ - EPS_T)
            return 0.5 * (a_ + b_)

        while t < t_stop:
            events = []
            for j in range(4):
                def ev(tt, yy, j=j):
                    return rbar(clamp(tt), yy, j)
                ev.terminal = True
                ev.direction = -1 if pos[j] else 1
                events.append(ev)
            frozen = list(s)
            sol = solve_ivp(lambda tt, yy: rhs(tt, clamp(tt), yy, frozen), (t, t_stop), y,
                            method="DOP853", rtol=RTOL, atol=ATOL, events=events,
                            dense_output=True, max_step=MAX_STEP)
            assert sol.status >= 0, sol.message
            if sol.status == 1:
                hit = [(te[0], j) for j, te in enumerate(sol.t_events) if len(te)]
                t_e, j = min(hit)
                segments.append((t, t_e, sol.sol, frozen, t_kink, t_stop))
                # (The root just left behind does not fire again: after a switch the event
                # looks for the opposite crossing.)
                y = sol.y_events[j][0]
                t = t_e
                switch(j, t)
                # Another wheel at its own root at the same instant (symmetric tracks): its
                # sign is already past zero, which no later sign change would reveal. Not a
                # wheel that switched a moment ago: its Rbar is the root's rounding.
                for k in range(4):
                    if k != j and t - last[k] >= SIGN_TOL_S:
                        r = rbar(clamp(t), y, k)
                        if (pos[k] and r < 0) or (not pos[k] and r > 0):
                            switch(k, t)
            else:
                segments.append((t, t_stop, sol.sol, frozen, t_kink, t_stop))
                t, y = t_stop, sol.y[:, -1]
    for j in range(4):
        if up[j] is not None:
            flights[j].append((up[j], t_max))
    res.q0, res.flights, res.segments = q0, flights, segments
    return res


def reference(study, base_dir):
    """The reference's summary columns for one study (no sweep) whose files are in base_dir."""
    v = study["speed_m_s"] if "speed_m_s" in study else study["speed_kmh"] / 3.6
    over = {k: val for k, val in study["vehicle"].items() if k != "preset"}
    assert study["vehicle"].get("preset", "gaz66") == "gaz66"
    veh = Vehicle(over)
    left, right = build_road(study["road"], v, base_dir)
    tyre = study.get("tyre", {"envelope": "point"})
    if tyre.get("envelope", "point") == "moving_average":
        L = tyre.get("length_m", 0.3)
        left, right = Envelope(left, L), Envelope(right, L)
    always = study.get("contact", "unilateral") == "always"
    res = simulate(veh, left, right, v, study["t_max_s"], always)
    return res.metrics(), res.events()



PROFILE = "rough-patch.csv"


def write_profile(path):
    """A small synthetic two-track profile in the layout of a measured one (0.1 m samples,
    heights to the micrometre): level for 4 m, then a patch of a few waves, different on the
    two tracks, faded in over 1 m."""
    x = np.round(np.arange(300) * 0.1, 10)
    fade = np.clip((x - 4.0) / 1.0, 0.0, 1.0)
    waves = [(0.018, 2.3, 0.0), (0.010, 1.1, 1.3), (0.006, 0.7, 2.1)]
    zl = fade * sum(a * np.sin(2 * math.pi * (x - 4.0) / lam + ph) for a, lam, ph in waves)
    zr = fade * sum(a * np.sin(2 * math.pi * (x - 4.3) / (1.15 * lam) + 0.5 * ph)
                    for a, lam, ph in waves)
    lines = ["# Synthetic two-track profile for tests/reference/obstacles.py: 0.1 m samples,",
             "# level for 4 m, then a few waves, different on the two tracks.",
             "x_m,z_left_m,z_right_m"]
    lines += [f"{a:.1f},{b:.6f},{c:.6f}" for a, b, c in zip(x, zl, zr)]
    path.write_text("\n".join(lines) + "\n")


def study(name, road, kmh, t_max, vehicle=None, **extra):
    return {"name": name, "vehicle": {"preset": "gaz66", **(vehicle or {})}, "road": road,
            "speed_kmh": kmh, "t_max_s": t_max, **extra}


ENVELOPE = {"envelope": "moving_average", "length_m": 0.3}
CASES = [
    # A kerb 0.1 m up under the left wheels only, seen through the envelope (a ramp over L):
    # the front left and rear left lift once each.
    study("kerb-up-envelope-15", {"kind": "step", "height_m": 0.1, "start_m": 2.0,
                                  "right": {"height_m": 0.0}}, 15, 2.0, tyre=ENVELOPE),
    # Steps up (left) and down (right) whose edges fall on the default 8 ms step grid: the
    # front at 0.4 s = 50 steps, the rear at 0.8 s (3.3 m at 8.25 m/s is 0.4 s).
    study("step-on-grid", {"kind": "step", "height_m": 0.12, "start_s": 0.4,
                           "right": {"height_m": -0.05}}, 29.7, 1.5),
    # A rectangular pothole 0.09 m deep under the right wheels, with the envelope.
    study("pothole-rect-envelope-40", {"kind": "pothole", "shape": "rectangular",
                                       "depth_m": 0.09, "length_m": 0.4, "start_m": 3.0,
                                       "left": {"depth_m": 0.0}}, 40, 1.5, tyre=ENVELOPE),
    # A bump under the left wheels at 300 km/h: flights of a third of a second.
    study("bump-fast-300", {"kind": "bump", "height_m": 0.06, "length_m": 1.0, "start_s": 0.2,
                            "right": {"height_m": 0.0}}, 300, 1.0),
    # The measured profile written by write_profile, with the envelope.
    study("measured-envelope-45", {"kind": "measured", "file": PROFILE}, 45, 2.0,
          tyre=ENVELOPE),
    # Contact "always" down a kerb of 0.08 m: the tyre pulls (negative loads, not clipped)
    # and T_LC is the time with Rbar < 0.
    study("always-kerb-down-30", {"kind": "step", "height_m": -0.08, "start_m": 2.0}, 30, 1.5,
          contact="always"),
    # Ramps of different heights and lengths on the two tracks.
    study("ramp-up-asym-35", {"kind": "ramp", "height_m": 0.08, "length_m": 0.3,
                              "start_m": 4.0, "right": {"height_m": 0.04, "length_m": 0.5}},
          35, 1.5),
    # Another truck over cosine potholes of different depths and starts on the two tracks.
    study("other-truck-pothole-50", {"kind": "pothole", "shape": "cosine", "depth_m": 0.08,
                                     "length_m": 0.7, "start_m": 3.0,
                                     "left": {"depth_m": 0.02, "start_m": 3.3}},
          50, 1.5, vehicle=OTHER_TRUCK),
]


def family(col):
    """The tolerance family of a summary column."""
    if col.startswith(("t_lc", "longest_flight", "first_lift_off")):
        return "time"
    if col.startswith("lift_offs"):
        return "count"
    if col.startswith("contact_fraction"):
        return "fraction"
    if col.startswith(("dlc", "peak_load_ratio")):
        return "ratio"
    if col.endswith("_n"):
        return "load"
    if col.startswith("stroke"):
        return "stroke"
    if col.endswith("_rad"):
        return "angle"
    assert col.startswith("body_accel"), col
    return "accel"


def tolerance(col, want, t_max):
    """Tolerance of column `col` (absolute, in its unit) given the reference's columns."""
    fam = family(col)
    if fam == "count":
        return 0.0
    if fam == "time":
        return TOL["time"]
    if fam == "fraction":
        return TOL["time"] / t_max
    if fam == "load":
        j = col.rsplit("_", 2)[-2]
        return TOL["load"] * want[f"static_load_{j}_n"]
    if fam == "ratio":
        return TOL["load"]
    if fam == "accel":
        return TOL["accel"] * abs(want[col])
    return TOL[fam]


def ridesweep_row(binary, path, out):
    subprocess.run([binary, "run", str(path), "--out", str(out), "--threads", "2", "--quiet",
                    "--force"], check=True)
    rows = ds.dataset(out / "summary", format="parquet").to_table().to_pylist()
    assert len(rows) == 1, f"{path}: {len(rows)} rows"
    return rows[0]


def compare(name, row, want, t_max):
    """(column, error, tolerance, ridesweep, reference) for every column of the reference."""
    out = []
    for col, ref in want.items():
        got = row[col]
        got = float("nan") if got is None else got
        if math.isnan(ref) or math.isnan(got):
            err = 0.0 if (math.isnan(ref) and math.isnan(got)) else math.inf
        else:
            err = abs(got - ref)
        out.append((col, err, tolerance(col, want, t_max), got, ref))
    return out


def stem(col):
    """The column's name with the wheel replaced by j (t_lc_j_s, dlc_j, ...)."""
    parts = col.split("_")
    return "_".join("j" if p in ("1", "2", "3", "4") else p for p in parts)


def main():
    binary, work = sys.argv[1], Path(sys.argv[2])
    work.mkdir(parents=True, exist_ok=True)
    start = time.monotonic()
    write_profile(work / PROFILE)
    worst = {}     # stem -> (fraction of tolerance, error, tolerance, case, column)
    failures = []
    for st in CASES:
        name = st["name"]
        path = work / f"{name}.json"
        path.write_text(json.dumps(st, indent=1) + "\n")
        t0 = time.monotonic()
        row = ridesweep_row(binary, path, work / name)
        t1 = time.monotonic()
        if row["status"] != "ok":
            failures.append(f"{name}: ridesweep status {row['status']}")
            continue
        want, events = reference(st, work)
        t2 = time.monotonic()
        rows = compare(name, row, want, st["t_max_s"])
        top = (-1.0, "")
        for col, err, tol, got, ref in rows:
            frac = (0.0 if err == 0 else math.inf) if tol == 0 else err / tol
            key = stem(col)
            if key not in worst or frac > worst[key][0]:
                worst[key] = (frac, err, tol, name, col)
            top = max(top, (frac, col))
            if frac > 1:
                failures.append(f"{name}: {col} ridesweep {got!r} reference {ref!r} "
                                f"(error {err:.3e}, tolerance {tol:.1e})")
        if st.get("contact") == "always":
            # The case is there for the tyre that pulls: its least load must be negative.
            least = min(row[f"dyn_load_min_{j}_n"] + row[f"static_load_{j}_n"] for j in range(1, 5))
            if not least < 0:
                failures.append(f"{name}: least road reaction {least!r} N, not negative")
        tlc = [row[f"t_lc_{j}_s"] for j in range(1, 5)]
        n = [row[f"lift_offs_{j}"] for j in range(1, 5)]
        print(f"{name}: T_LC {['%.6f' % x for x in tlc]} s, lift-offs {n}, solver events "
              f"{row.get('solver_events')} (reference {events}); largest error "
              f"{top[0]:.2g} of its tolerance ({top[1]}); ridesweep {t1 - t0:.1f} s, "
              f"reference {t2 - t1:.1f} s")
    print()
    print(f"{'column':28s} {'worst error':>12s} {'tolerance':>10s} {'fraction':>9s}  case")
    for key, (frac, err, tol, name, col) in worst.items():
        print(f"{key:28s} {err:12.3e} {tol:10.1e} {frac:9.2g}  {name} ({col})")
    elapsed = time.monotonic() - start
    if failures:
        for f in failures:
            print("FAIL", f)
        print(f"SciPy obstacle reference: {len(failures)} failures in {len(CASES)} cases, "
              f"{elapsed:.1f} s")
        sys.exit(1)
    print(f"SciPy obstacle reference: {len(CASES)} cases, {len(worst)} columns (per wheel) within "
          f"tolerance, {elapsed:.1f} s")


if __name__ == "__main__":
    main()
