"""Independent reference for ridesweep's summary: the 7-DOF model of MODEL.md in its force form
(sections 2-4), integrated with SciPy's DOP853 at tight tolerances, contact switches located as
events of solve_ivp (Rbar_j = 0), road kinks as segment ends. Compares with ridesweep's default
solver: T_LC and lift-offs per wheel, and, from the dense SciPy trajectory, the peak road
reaction, the static load, the RMS dynamic tyre load, the suspension strokes' extremes, the
body's peak vertical acceleration, pitch and roll.

Usage: reference.py RIDESWEEP_BINARY WORK_DIR
"""

import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

G = 9.81
# GAZ-66, MODEL.md section 6, by the names of STUDY.md's `vehicle` overrides.
GAZ66 = {
    "m_b": 2200.0, "m_c1": 660.0, "m_c2": 580.0,
    "j_bx": 756.0, "j_by": 2750.0, "j_c1": 178.2, "j_c2": 156.6,
    "k_tf": 246000.0, "k_tr": 196000.0, "c_tf": 1500.0, "c_tr": 1500.0,
    "k_lf": 800000.0, "k_lr": 800000.0, "c_lf": 62000.0, "c_lr": 62000.0,
    "a1": 1.563, "a2": 1.737, "b": 0.90, "c": 0.60,
}
# Tolerance of the comparison [s]: the default solver's claim.
TOL_S = 1e-6
# Tolerances of the other columns (see check_metrics): road reactions [fraction of the wheel's
# static load; the same, absolute, for the ratios dlc_j and peak_load_ratio_j], strokes [m],
# angles [rad], the body's acceleration [relative]. Measured worst errors are below a third of
# them; the reference's own values move by < 1e-6 of them at 4x finer sampling.
TOL_LOAD_REL = 1e-4
TOL_STROKE_M = 1e-6
TOL_ANGLE_RAD = 1e-7
TOL_ACCEL_REL = 1e-3
# Sampling step of the dense output [s] before the local refinement of the extrema, how many of
# the largest sampled local maxima of each quantity are refined, and the Gauss-Legendre nodes
# per DOP853 step for the integral of the squared dynamic load.
SAMPLE_S = 2e-4
REFINE = 4
GL_NODES = 8
# One-sided road limits at the ends of a segment (road kinks are segment ends) [m].
NUDGE_M = 1e-12


class Vehicle:
    """The parameters of MODEL.md section 6, per wheel where they are per axle."""

    def __init__(self, overrides=None):
        p = dict(GAZ66)
        for k, v in (overrides or {}).items():
            assert k in p, f"unknown vehicle parameter {k}"
            p[k] = float(v)
        self.p = p
        self.mb, self.mc1, self.mc2 = p["m_b"], p["m_c1"], p["m_c2"]
        self.jbx, self.jby, self.jc1, self.jc2 = p["j_bx"], p["j_by"], p["j_c1"], p["j_c2"]
        self.a1, self.a2, self.b, self.c = p["a1"], p["a2"], p["b"], p["c"]
        self.da = self.a1 + self.a2
        self.kt = [p["k_tf"], p["k_tf"], p["k_tr"], p["k_tr"]]
        self.ct = [p["c_tf"], p["c_tf"], p["c_tr"], p["c_tr"]]
        self.kl = [p["k_lf"], p["k_lf"], p["k_lr"], p["k_lr"]]
        self.cl = [p["c_lf"], p["c_lf"], p["c_lr"], p["c_lr"]]

    def points(self, q):
        """Body attachment points 1-4, axle points 5-8, tyre points 1'-4' (MODEL.md 2).
        `q` may hold one state or arrays of states (one row per coordinate)."""
        a1, a2, b, c = self.a1, self.a2, self.b, self.c
        zb, phb, psb, zc1, psc1, zc2, psc2 = q
        body = [zb + a1 * phb + c * psb, zb + a1 * phb - c * psb,
                zb - a2 * phb + c * psb, zb - a2 * phb - c * psb]
        axle = [zc1 + c * psc1, zc1 - c * psc1, zc2 + c * psc2, zc2 - c * psc2]
        tyre = [zc1 + b * psc1, zc1 - b * psc1, zc2 + b * psc2, zc2 - b * psc2]
        return body, axle, tyre

    def suspension(self, y):
        """Suspension forces F_Tj (MODEL.md 3) and strokes z_{j+4} - z_j."""
        q, qd = y[:7], y[7:]
        body, axle, _ = self.points(q)
        body_d, axle_d, _ = self.points(qd)
        ft = [self.kt[j] * (axle[j] - body[j]) + self.ct[j] * (axle_d[j] - body_d[j])
              for j in range(4)]
        return ft, [axle[j] - body[j] for j in range(4)]


class Track:
    """Sine (`sine`) or parabolic pulse (`parabolic_pulse`) starting at x0 [m]."""

    def __init__(self, kind, q, length, x0):
        self.kind, self.q, self.length, self.x0 = kind, q, length, x0

    def kinks(self):
        if self.kind == "sine":
            return [self.x0]
        return [self.x0, self.x0 + self.length]

    def eval(self, x):
        """Height [m] and slope [-], right-hand limits (segments start after a kink); `x` a
        number or an array."""
        u = np.asarray(x, dtype=float) - self.x0
        if self.kind == "sine":
            k = 2 * math.pi / self.length
            on = u >= 0
            z, dz = self.q * np.sin(k * u), self.q * k * np.cos(k * u)
        else:
            on = (u >= 0) & (u < self.length)
            a = 4 * self.q / self.length**2
            z, dz = -a * u * (u - self.length), -a * (2 * u - self.length)
        z, dz = np.where(on, z, 0.0), np.where(on, dz, 0.0)
        if z.ndim == 0:
            return float(z), float(dz)
        return z, dz


class Result:
    """The SciPy solution: flights per wheel, the static state, and the dense trajectory as
    segments (t0, t1, OdeSolution, contact state) between road kinks and contact switches."""

    def __init__(self, veh, tracks, off, v, t_max, q0, flights, segments):
        self.veh, self.tracks, self.off, self.v, self.t_max = veh, tracks, off, v, t_max
        self.q0, self.flights, self.segments = q0, flights, segments

    def road(self, t, j, nudge=0.0):
        z, dz = self.tracks[j].eval(self.v * t - self.off[j] + nudge)
        return z, self.v * dz

    def rbar(self, t, y, j, nudge=0.0):
        """Tyre test quantity Rbar_j (MODEL.md 3); `t`, `y` one instant or arrays of them."""
        veh = self.veh
        _, _, tyre = veh.points(y[:7])
        _, _, tyre_d = veh.points(y[7:])
        z, zd = self.road(t, j, nudge)
        return veh.kl[j] * (z - tyre[j]) + veh.cl[j] * (zd - tyre_d[j])

    def quantities(self, t, y, s, nudge=0.0):
        """The quantities whose extremes the summary reports, at instants `t` (array) with
        states `y` (14 x len(t)) in contact state `s`; `nudge` picks a one-sided road limit."""
        veh = self.veh
        ft, stroke = veh.suspension(y)
        out = {}
        for j in range(4):
            out[f"r_{j}"] = (np.maximum(self.rbar(t, y, j, nudge), 0.0) if s[j]
                             else np.zeros_like(t))
            out[f"stroke+_{j}"] = stroke[j]
            out[f"stroke-_{j}"] = -stroke[j]
        out["accel"] = np.abs((ft[0] + ft[1] + ft[2] + ft[3] - veh.mb * G) / veh.mb)
        out["pitch"] = np.abs(y[1])
        out["roll"] = np.abs(y[2])
        return out

    def r_static(self):
        y = np.concatenate([self.q0, np.zeros(7)])
        return [float(self.rbar(0.0, y, j)) for j in range(4)]

    def metrics(self):
        """The summary's columns from the dense trajectory: the extrema from samples every
        SAMPLE_S refined by a bounded local search, the segments' ends with their one-sided
        road limits; the RMS dynamic load by Gauss-Legendre quadrature per DOP853 step."""
        best = {}
        candidates = {}
        sq = [0.0] * 4
        rs = self.r_static()
        for k, (a, b, sol, s) in enumerate(self.segments):
            # Ends: the right-hand limit at the start, the left-hand one at the end.
            for te, nudge in ((a, NUDGE_M), (b, -NUDGE_M)):
                ye = sol(te)[:, None]
                for key, val in self.quantities(np.array([te]), ye, s, nudge).items():
                    best[key] = max(best.get(key, -np.inf), float(val[0]))
            n = max(int(math.ceil((b - a) / SAMPLE_S)), 4) + 1
            tt = np.linspace(a, b, n)
            for key, val in self.quantities(tt, sol(tt), s).items():
                inner = np.nonzero((val[1:-1] >= val[:-2]) & (val[1:-1] >= val[2:]))[0] + 1
                for i in inner:
                    candidates.setdefault(key, []).append((float(val[i]), k, tt[i - 1], tt[i + 1]))
            # ∫ (R_j - R_j,static)^2 dt over the segment.
            steps = np.clip(np.asarray(sol.ts), a, b)
            x, w = np.polynomial.legendre.leggauss(GL_NODES)
            lo, hi = steps[:-1], steps[1:]
            nodes = (0.5 * (hi - lo)[:, None] * (x[None, :] + 1) + lo[:, None]).ravel()
            weights = (0.5 * (hi - lo)[:, None] * w[None, :]).ravel()
            yn = sol(nodes)
            for j in range(4):
                if s[j]:
                    r = np.maximum(self.rbar(nodes, yn, j), 0.0)
                    sq[j] += float(np.sum(weights * (r - rs[j]) ** 2))
                else:
                    sq[j] += (b - a) * rs[j] ** 2
        # Refine the largest sampled local maxima of each quantity.
        for key, cands in candidates.items():
            for _, k, lo, hi in sorted(cands, reverse=True)[:REFINE]:
                a, b, sol, s = self.segments[k]

                def f(t):
                    return -float(self.quantities(np.array([t]), sol(t)[:, None], s)[key][0])

                res = minimize_scalar(f, bounds=(lo, hi), method="bounded",
                                      options={"xatol": 1e-13})
                best[key] = max(best[key], -res.fun, -f(lo), -f(hi))
        m = {}
        for j in range(4):
            m[f"r_max_{j + 1}_n"] = best[f"r_{j}"]
            m[f"static_load_{j + 1}_n"] = rs[j]
            # sqrt((1/t_max) ∫_0^t_max (R_Dj - R_Dj,static)^2 dt), R_Dj = 0 in flight.
            m[f"dyn_load_rms_{j + 1}_n"] = math.sqrt(sq[j] / self.t_max)
            m[f"dlc_{j + 1}"] = m[f"dyn_load_rms_{j + 1}_n"] / rs[j]
            m[f"peak_load_ratio_{j + 1}"] = m[f"r_max_{j + 1}_n"] / rs[j]
            m[f"stroke_max_{j + 1}_m"] = best[f"stroke+_{j}"]
            m[f"stroke_min_{j + 1}_m"] = -best[f"stroke-_{j}"]
        m["body_accel_peak_m_per_s2"] = best["accel"]
        m["body_pitch_peak_rad"] = best["pitch"]
        m["body_roll_peak_rad"] = best["roll"]
        return {k: float(x) for k, x in m.items()}

    def t_lc(self):
        return [sum(b - a for a, b in f) for f in self.flights], [len(f) for f in self.flights]


def simulate(veh, left, right, v, t_max):
    tracks = [left, right, left, right]
    off = [0.0, 0.0, veh.da, veh.da]
    res = Result(veh, tracks, off, v, t_max, None, None, None)
    rbar = res.rbar
    mb, mc1, mc2, jby, jbx, jc1, jc2 = veh.mb, veh.mc1, veh.mc2, veh.jby, veh.jbx, veh.jc1, veh.jc2
    a1, a2, b, c = veh.a1, veh.a2, veh.b, veh.c

    def rhs(t, y, s):
        ft, _ = veh.suspension(y)
        rd = [s[j] * rbar(t, y, j) for j in range(4)]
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

    # Static equilibrium (MODEL.md 5): solve K q0 = F0 through the force form.
    def static_residual(q):
        return rhs(0.0, np.concatenate([q, np.zeros(7)]), [1, 1, 1, 1])[7:]

    q0 = np.zeros(7)
    jac = np.zeros((7, 7))
    base = static_residual(q0)
    for i in range(7):
        e = np.zeros(7)
        e[i] = 1e-3
        jac[:, i] = (static_residual(e) - base) / 1e-3
    q0 = np.linalg.solve(jac, -base)
    y = np.concatenate([q0, np.zeros(7)])

    kinks = sorted({(x + off[j]) / v for j in range(4) for x in tracks[j].kinks()})
    stops = [t for t in kinks if 0 < t < t_max] + [t_max]
    s = [1, 1, 1, 1]
    t = 0.0
    flights = [[] for _ in range(4)]
    segments = []
    up = [None] * 4

    def switch(j, t_now):
        if s[j]:
            up[j] = t_now
        else:
            flights[j].append((up[j], t_now))
            up[j] = None
        s[j] = 1 - s[j]

    for t_stop in stops:
        # Immediate switches right after a kink: the sign of Rbar's right-hand limit.
        for j in range(4):
            r = rbar(t, y, j, NUDGE_M)
            if (s[j] and r < 0) or (not s[j] and r >= 0):
                switch(j, t)
        while t < t_stop:
            events = []
            for j in range(4):
                def ev(tt, yy, j=j):
                    return rbar(tt, yy, j)
                ev.terminal = True
                ev.direction = -1 if s[j] else 1
                events.append(ev)
            frozen = list(s)
            sol = solve_ivp(lambda tt, yy: rhs(tt, yy, frozen), (t, t_stop), y, method="DOP853",
                            rtol=1e-12, atol=1e-13, events=events, dense_output=True)
            if sol.status == 1:
                hit = [(te[0], j) for j, te in enumerate(sol.t_events) if len(te)]
                t_e, j = min(hit)
                segments.append((t, t_e, sol.sol, frozen))
                # (The root just left behind does not fire again: after a switch the event
                # looks for the opposite crossing. A root at the start is another wheel's.)
                y = sol.y_events[j][0]
                t = t_e
                switch(j, t)
                # Another wheel at its own root at the same instant (symmetric tracks): its
                # sign is already past zero, which no later sign change would reveal.
                for k in range(4):
                    if k != j:
                        r = rbar(t, y, k)
                        if (s[k] and r < 0) or (not s[k] and r > 0):
                            switch(k, t)
            else:
                segments.append((t, t_stop, sol.sol, frozen))
                t, y = t_stop, sol.y[:, -1]
    for j in range(4):
        if up[j] is not None:
            flights[j].append((up[j], t_max))
    res.q0, res.flights, res.segments = q0, flights, segments
    return res


# A vehicle other than the GAZ-66: every parameter of MODEL.md section 6 changed (as STUDY.md's
# `vehicle` overrides on the preset), left and right tracks different so that the roll
# inertias matter.
OTHER_TRUCK = {
    "m_b": 2600.0, "m_c1": 700.0, "m_c2": 620.0,
    "j_bx": 900.0, "j_by": 3100.0, "j_c1": 200.0, "j_c2": 170.0,
    "k_tf": 270000.0, "k_tr": 180000.0, "c_tf": 2500.0, "c_tr": 1800.0,
    "k_lf": 750000.0, "k_lr": 850000.0, "c_lf": 55000.0, "c_lr": 65000.0,
    "a1": 1.5, "a2": 1.8, "b": 0.95, "c": 0.55,
}

CASES = [
    # (name, road kind, left (amplitude, wavelength, start), right (...), km/h, t_max,
    #  vehicle overrides)
    # Issue 8, defect 1: right start 25 default steps after the left one (one rear lift-off).
    ("kink-on-grid", "sine", (0.065, 7.0, 0.5), (0.065, 7.0, 0.7), 55.0, 5.0, None),
    # Parabolic pulse under the left wheels only (front and rear left lift once each).
    ("pulse-left-20", "parabolic_pulse", (0.05, 0.6, 0.5), (0.0, 0.6, 0.5), 20.0, 2.0, None),
    # Pulses of different heights and starts on the two tracks (the front left lifts twice).
    ("pulse-asym-15", "parabolic_pulse", (0.05, 0.6, 0.5), (0.03, 0.6, 0.55), 15.0, 2.0, None),
    # Sine tracks of different amplitudes, wavelengths and starts: eleven flights on three
    # wheels, none at the same instant as another.
    ("sine-asym-60", "sine", (0.065, 7.0, 0.5), (0.03, 5.0, 0.6), 60.0, 2.5, None),
    # Another truck on sine tracks of different amplitudes, wavelengths and starts.
    ("other-truck-sine-55", "sine", (0.06, 6.0, 0.4), (0.04, 4.5, 0.55), 55.0, 2.5, OTHER_TRUCK),
]

# Columns compared besides T_LC and lift-offs: (column, tolerance kind).
METRIC_COLUMNS = (
    [(f"{c}_{j}_n", "load") for c in ("static_load", "r_max", "dyn_load_rms")
     for j in range(1, 5)]
    + [(f"{c}_{j}", "ratio") for c in ("dlc", "peak_load_ratio") for j in range(1, 5)]
    + [(f"{c}_{j}_m", "stroke") for c in ("stroke_max", "stroke_min") for j in range(1, 5)]
    + [("body_accel_peak_m_per_s2", "accel"), ("body_pitch_peak_rad", "angle"),
       ("body_roll_peak_rad", "angle")]
)


def ridesweep_summary(binary, work, name, kind, left, right, kmh, t_max, vehicle):
    study = {
        "name": name,
        "vehicle": {"preset": "gaz66", **(vehicle or {})},
        "road": {
            "kind": kind,
            "amplitude_m": left[0], "wavelength_m": left[1], "start_s": left[2],
            "right": {"amplitude_m": right[0], "wavelength_m": right[1], "start_s": right[2]},
        },
        "speed_kmh": kmh,
        "t_max_s": t_max,
    }
    path = work / f"{name}.json"
    path.write_text(json.dumps(study))
    out = work / name
    subprocess.run([binary, "run", str(path), "--out", str(out), "--quiet", "--force"],
                   check=True)
    row = pq.read_table(sorted((out / "summary").glob("part-*.parquet"))[0]).to_pylist()[0]
    assert row["status"] == "ok", f"{name}: status {row['status']}"
    return row


def check_metrics(name, row, want):
    """Errors of the metric columns, each as a fraction of its tolerance; fails past 1."""
    errors = {}
    failures = []
    for col, kind in METRIC_COLUMNS:
        got, ref = row[col], want[col]
        err = abs(got - ref)
        if kind == "load":
            # Relative to the wheel's static load (the column's natural scale).
            j = col.rsplit("_", 2)[-2]
            scale = err / (TOL_LOAD_REL * want[f"static_load_{j}_n"])
        elif kind == "ratio":
            # Loads over the static load: the loads' tolerance.
            scale = err / TOL_LOAD_REL
        elif kind == "stroke":
            scale = err / TOL_STROKE_M
        elif kind == "angle":
            scale = err / TOL_ANGLE_RAD
        else:
            scale = err / (TOL_ACCEL_REL * abs(ref))
        errors[col] = (err, scale, got, ref)
        if scale > 1:
            failures.append(f"{name}: {col} ridesweep {got!r} reference {ref!r} "
                            f"(error {err:.3e})")
    return errors, failures


def main():
    binary, work = sys.argv[1], Path(sys.argv[2])
    work.mkdir(parents=True, exist_ok=True)
    start = time.monotonic()
    worst = (0.0, None)
    worst_cols = {}
    failures = []
    for name, kind, left, right, kmh, t_max, vehicle in CASES:
        v = kmh / 3.6
        veh = Vehicle(vehicle)
        lt = Track(kind, left[0], left[1], v * left[2])
        rt = Track(kind, right[0], right[1], v * right[2])
        ref = simulate(veh, lt, rt, v, t_max)
        want, want_n = ref.t_lc()
        row = ridesweep_summary(binary, work, name, kind, left, right, kmh, t_max, vehicle)
        got = [row[f"t_lc_{j + 1}_s"] for j in range(4)]
        got_n = [row[f"lift_offs_{j + 1}"] for j in range(4)]
        err = max(abs(a - b) for a, b in zip(got, want))
        worst = max(worst, (err, name))
        print(f"{name}: T_LC ridesweep {['%.9f' % x for x in got]} reference "
              f"{['%.9f' % x for x in want]} lift-offs {got_n} / {want_n}: error {err:.2e} s")
        assert got_n == want_n, f"{name}: lift-off counts {got_n} vs {want_n}"
        assert err < TOL_S, f"{name}: T_LC error {err:.2e} s"
        errors, fails = check_metrics(name, row, ref.metrics())
        failures += fails
        for col, e in errors.items():
            if col not in worst_cols or e[1] > worst_cols[col][1][1]:
                worst_cols[col] = (name, e)
        top = max(errors.items(), key=lambda kv: kv[1][1])
        print(f"  {len(errors)} metric columns, largest error {top[1][0]:.2e} in {top[0]} "
              f"({top[1][1]:.2g} of its tolerance)")
    print("Worst error per metric column (error, fraction of tolerance, case):")
    for col, _ in METRIC_COLUMNS:
        name, (err, scale, got, ref) = worst_cols[col]
        print(f"  {col:26s} {err:.3e}  {scale:8.2g}  {name}")
    for f in failures:
        print("FAIL", f)
    assert not failures, f"{len(failures)} metric columns outside their tolerance"
    print(f"SciPy reference: {len(CASES)} cases, worst T_LC error {worst[0]:.2e} s "
          f"({worst[1]}), {len(METRIC_COLUMNS)} metric columns within tolerance, "
          f"{time.monotonic() - start:.1f} s")


if __name__ == "__main__":
    main()
