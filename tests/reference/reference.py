"""Independent reference for T_LC: the 7-DOF model of MODEL.md in its force form (sections 2-4),
integrated with SciPy's DOP853 at tight tolerances, contact switches located as events of
solve_ivp (Rbar_j = 0), road kinks as segment ends. Compares with ridesweep's default solver.

Usage: reference.py RIDESWEEP_BINARY WORK_DIR
"""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
from scipy.integrate import solve_ivp

G = 9.81
# GAZ-66, MODEL.md section 6.
MB, MC1, MC2 = 2200.0, 660.0, 580.0
JBX, JBY, JC1, JC2 = 756.0, 2750.0, 178.2, 156.6
KTF, KTR, CTF, CTR = 246000.0, 196000.0, 1500.0, 1500.0
KLF, KLR, CLF, CLR = 800000.0, 800000.0, 62000.0, 62000.0
A1, A2, B, C = 1.563, 1.737, 0.90, 0.60
DA = A1 + A2
KT = [KTF, KTF, KTR, KTR]
CT = [CTF, CTF, CTR, CTR]
KL = [KLF, KLF, KLR, KLR]
CL = [CLF, CLF, CLR, CLR]
# Tolerance of the comparison [s]: the default solver's claim.
TOL_S = 1e-6


def points(q):
    """Body attachment points 1-4, axle points 5-8, tyre points 1'-4' (MODEL.md 2)."""
    zb, phb, psb, zc1, psc1, zc2, psc2 = q
    body = [zb + A1 * phb + C * psb, zb + A1 * phb - C * psb,
            zb - A2 * phb + C * psb, zb - A2 * phb - C * psb]
    axle = [zc1 + C * psc1, zc1 - C * psc1, zc2 + C * psc2, zc2 - C * psc2]
    tyre = [zc1 + B * psc1, zc1 - B * psc1, zc2 + B * psc2, zc2 - B * psc2]
    return body, axle, tyre


class Track:
    """Sine (`sine`) or parabolic pulse (`parabolic_pulse`) starting at x0 [m]."""

    def __init__(self, kind, q, length, x0):
        self.kind, self.q, self.length, self.x0 = kind, q, length, x0

    def kinks(self):
        if self.kind == "sine":
            return [self.x0]
        return [self.x0, self.x0 + self.length]

    def eval(self, x):
        """Height [m] and slope [-], right-hand limits (segments start after a kink)."""
        u = x - self.x0
        if u < 0:
            return 0.0, 0.0
        if self.kind == "sine":
            k = 2 * math.pi / self.length
            return self.q * math.sin(k * u), self.q * k * math.cos(k * u)
        if u >= self.length:
            return 0.0, 0.0
        a = 4 * self.q / self.length**2
        return -a * u * (u - self.length), -a * (2 * u - self.length)


def simulate(left, right, v, t_max, seg_eps=0.0):
    tracks = [left, right, left, right]
    off = [0.0, 0.0, DA, DA]

    def road(t, j, nudge=0.0):
        x = v * t - off[j]
        z, dz = tracks[j].eval(x + nudge)
        return z, v * dz

    def rbar(t, y, j, nudge=0.0):
        q, qd = y[:7], y[7:]
        _, _, tyre = points(q)
        _, _, tyre_d = points(qd)
        z, zd = road(t, j, nudge)
        return KL[j] * (z - tyre[j]) + CL[j] * (zd - tyre_d[j])

    def rhs(t, y, s):
        q, qd = y[:7], y[7:]
        body, axle, _ = points(q)
        body_d, axle_d, _ = points(qd)
        ft = [KT[j] * (axle[j] - body[j]) + CT[j] * (axle_d[j] - body_d[j]) for j in range(4)]
        rd = [s[j] * rbar(t, y, j) for j in range(4)]
        qdd = [
            (ft[0] + ft[1] + ft[2] + ft[3] - MB * G) / MB,
            (A1 * (ft[0] + ft[1]) - A2 * (ft[2] + ft[3])) / JBY,
            (C * (ft[0] - ft[1] + ft[2] - ft[3])) / JBX,
            (-(ft[0] + ft[1]) + rd[0] + rd[1] - MC1 * G) / MC1,
            (-C * (ft[0] - ft[1]) + B * (rd[0] - rd[1])) / JC1,
            (-(ft[2] + ft[3]) + rd[2] + rd[3] - MC2 * G) / MC2,
            (-C * (ft[2] - ft[3]) + B * (rd[2] - rd[3])) / JC2,
        ]
        return np.concatenate([qd, qdd])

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
            r = rbar(t, y, j, 1e-12)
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
                            rtol=1e-12, atol=1e-13, events=events, dense_output=False)
            if sol.status == 1:
                hit = [(te[0], j) for j, te in enumerate(sol.t_events) if len(te)]
                t_e, j = min(hit)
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
                t, y = t_stop, sol.y[:, -1]
    for j in range(4):
        if up[j] is not None:
            flights[j].append((up[j], t_max))
    return [sum(b - a for a, b in f) for f in flights], [len(f) for f in flights]


CASES = [
    # Issue 8, defect 1: right start 25 default steps after the left one (one rear lift-off).
    ("kink-on-grid", "sine", (0.065, 7.0, 0.5), (0.065, 7.0, 0.7), 55.0, 5.0),
    # Parabolic pulse under the left wheels only (front and rear left lift once each).
    ("pulse-left-20", "parabolic_pulse", (0.05, 0.6, 0.5), (0.0, 0.6, 0.5), 20.0, 2.0),
    # Pulses of different heights and starts on the two tracks (the front left lifts twice).
    ("pulse-asym-15", "parabolic_pulse", (0.05, 0.6, 0.5), (0.03, 0.6, 0.55), 15.0, 2.0),
    # Sine tracks of different amplitudes, wavelengths and starts: eleven flights on three
    # wheels, none at the same instant as another.
    ("sine-asym-60", "sine", (0.065, 7.0, 0.5), (0.03, 5.0, 0.6), 60.0, 2.5),
]


def ridesweep_t_lc(binary, work, name, kind, left, right, kmh, t_max):
    study = {
        "name": name,
        "vehicle": {"preset": "gaz66"},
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
    table = pq.read_table(sorted((out / "summary").glob("part-*.parquet"))[0]).to_pylist()[0]
    return ([table[f"t_lc_{j + 1}_s"] for j in range(4)],
            [table[f"lift_offs_{j + 1}"] for j in range(4)])


def main():
    binary, work = sys.argv[1], Path(sys.argv[2])
    work.mkdir(parents=True, exist_ok=True)
    worst = 0.0
    for name, kind, left, right, kmh, t_max in CASES:
        v = kmh / 3.6
        lt = Track(kind, left[0], left[1], v * left[2])
        rt = Track(kind, right[0], right[1], v * right[2])
        want, want_n = simulate(lt, rt, v, t_max)
        got, got_n = ridesweep_t_lc(binary, work, name, kind, left, right, kmh, t_max)
        err = max(abs(a - b) for a, b in zip(got, want))
        worst = max(worst, err)
        print(f"{name}: T_LC ridesweep {['%.9f' % x for x in got]} reference "
              f"{['%.9f' % x for x in want]} lift-offs {got_n} / {want_n}: error {err:.2e} s")
        assert got_n == want_n, f"{name}: lift-off counts {got_n} vs {want_n}"
        assert err < TOL_S, f"{name}: T_LC error {err:.2e} s"
    print(f"SciPy reference: {len(CASES)} cases, worst T_LC error {worst:.2e} s")


if __name__ == "__main__":
    main()
