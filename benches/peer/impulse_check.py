"""Would an impulse map be accurate enough for the impact damper's short contacts? (issue 14, item 1a)

One ball (2.1 g, the thesis's 8 mm steel ball) hits the cavity wall of a bar reduced to one 725 Hz mode with modal
mass M at the ball (0.036 kg ~ the tip's, 0.1 kg further in). The reference integrates the Hertz-Flores contact
(K = 4.7e10 N/m^1.5, conforming 8 / 8.33 mm, e = 0.6) with the bar's own spring acting during the contact; the
impulse map applies the two-body impulse (1 + e_eff) v_rel m* (m* the reduced mass) at an instant (at onset, or at the force centroid,
0.366 t_c for e = 0.6) and lets both bodies move freely otherwise. Printed: the impulse error and the bar's and
ball's velocity errors 0.2 ms after release, relative to the impulse's own effect.

Run: target/peer-venv/bin/python benches/peer/impulse_check.py   (numpy + scipy; benches/peer/run.sh makes the venv)
Result (2026-12-25): 0.1-9 % impulse error at the centroid, 0.2-40 % at onset, largest where the bar's elastic
acceleration times t_c is comparable to the approach speed; see README, "Benchmarks".
"""

import numpy as np
from scipy.integrate import solve_ivp

M_BALL = 2.1071e-3  # kg
K_HERTZ = 4.7e10  # N/m^1.5
E = 0.6
CHI = 8 * (1 - E) / (5 * E)  # Flores
OMEGA = 2 * np.pi * 725.0  # rad/s
# Flores on a rigid wall, e = 0.6, from boresim's contact::hertz_type_impact_timing (checked against SciPy there)
E_EFF = 0.57728
CENTROID = 0.3660


def free(t0, y, t1):
    """Bar as an undamped oscillator, ball ballistic (no gravity), from t0 to t1."""
    u, ud, x, xd = y
    dt = t1 - t0
    c, s = np.cos(OMEGA * dt), np.sin(OMEGA * dt)
    return np.array([u * c + ud / OMEGA * s, -u * OMEGA * s + ud * c, x + xd * dt, xd])


def reference(m_bar, v, u0, ud0):
    def rhs(_t, y):
        u, ud, x, xd = y
        d, dd = x - u, xd - ud
        f = max(K_HERTZ * d**1.5 * (1 + CHI * dd / v), 0.0) if d > 0 else 0.0
        return [ud, -OMEGA**2 * u + f / m_bar, xd, -f / M_BALL]

    def release(_t, y):
        return y[2] - y[0]

    release.terminal, release.direction = True, -1
    s = solve_ivp(rhs, [1e-12, 1e-3], [u0, ud0, u0, ud0 + v], events=release, rtol=1e-11, atol=1e-16, max_step=1e-7)
    return s.t_events[0][0], s.y_events[0][0]


def main():
    print("M_bar  v     u0      ud0  | t_c    a*t_c/v | impulse err (onset, centroid) | bar / ball velocity err at centroid")
    for m_bar in (0.036, 0.1):
        for v in (0.02, 0.05, 0.1):
            for u0, ud0 in ((0.0, 0.1), (2e-5, 0.0), (-2e-5, 0.0)):
                tc, ye = reference(m_bar, v, u0, ud0)
                t_cmp = tc + 2e-4
                ref = free(tc, ye, t_cmp)
                p_ref = M_BALL * ((ud0 + v) - ye[3])
                errs = []
                for t_imp in (0.0, CENTROID * tc):
                    y = free(0.0, [u0, ud0, u0, ud0 + v], t_imp)
                    p = (1 + E_EFF) * (y[3] - y[1]) / (1 / M_BALL + 1 / m_bar)
                    y[3] -= p / M_BALL
                    y[1] += p / m_bar
                    out = free(t_imp, y, t_cmp)
                    errs.append((p / p_ref - 1, abs(out[1] - ref[1]) / (p_ref / m_bar), abs(out[3] - ref[3]) / (p_ref / M_BALL)))
                bias = OMEGA**2 * u0 * tc / v
                print(
                    f"{m_bar:5.3f} {v:5.2f} {u0:+.0e} {ud0:4.1f} | {tc * 1e6:4.1f}us {bias:+6.3f} | "
                    f"{errs[0][0]:+.2e} {errs[1][0]:+.2e} | {errs[1][1]:.1e} / {errs[1][2]:.1e}"
                )


if __name__ == "__main__":
    main()
