#!/usr/bin/env python3
"""boresim against the compiled peer (../shared/peer), the same cases in one go (issue 14, item 4).

For each frequency ratio: the peer's wall seconds per simulated second, timed in-process after JIT compilation
(time_peer.py, one start per seed), and boresim's, timed as a whole process (`boresim run DOC --quiet`, parsing
and output included), both on one core; the medians, their ratio, and each side's ensemble gain with its standard
error. Thesis L/D bar, 2*L/D-3 balls of Ø8 mm in a Ø8.33 mm cavity (0.165 mm radial free travel), e = 0.6,
mu = 0.1, conforming Hertz, Table 3 modal damping, F_x0 = 1.78 N, F_y0 = 1.2 F_x0, rtol 1e-7.

    python3 benches/peer/compare.py [--omega 0.90 0.98] [--starts 5] [--ld 7] [--ntrans 200] [--nmeas 600]
        [--boresim target/release/boresim] [--peer ../shared/peer] [--cpu 1]

Use benches/peer/run.sh, which makes the venv (numpy scipy numba mpmath) and the release binary.
"""
import argparse, json, os, statistics, subprocess, sys, tempfile, time

ZETA_TABLE3 = {3: 0.025, 4: 0.020, 5: 0.010, 6: 0.0055, 7: 0.0045, 8: 0.0033, 9: 0.0035}


def boresim_doc(ld, omega, ntrans, nmeas, seed):
    """The peer's case as a boresim forced_response document (thesis bar: Table 1, clamp 105 mm at 4.25e10 N/m²)."""
    zeta = ZETA_TABLE3[int(round(ld))]
    return {
        "kind": "forced_response",
        "bar": {"overhang_m": 0.016 * ld, "diameter_m": 0.016, "area_m2": 0.000164, "second_moment_m4": 2.84e-09,
                "density_kg_m3": 7860, "youngs_modulus_pa": 2.0e11, "poisson_ratio": 0.33},
        "clamp": {"length_m": 0.105, "winkler_modulus_n_m2": 4.25e10},
        "modes": 2,
        "modal_damping": [zeta, zeta],
        "damper": {"balls": int(round(2 * ld - 3)), "ball_diameter_m": 0.008, "ball_mass_kg": 0.0021071,
                   "cavity_diameter_m": 0.00833, "restitution": 0.6, "friction_coefficient": 0.1},
        "excitation": {"force_x_n": 1.78, "force_y_n": 1.2 * 1.78, "frequency_ratio": omega},
        "simulation": {"transient_periods": ntrans, "measured_periods": nmeas, "relative_tolerance": 1e-7},
        "ensemble": 1,
        "seed": seed,
    }


def mean_se(xs):
    m = statistics.fmean(xs)
    se = statistics.stdev(xs) / len(xs) ** 0.5 if len(xs) > 1 else float("nan")
    return m, se


def run_boresim(exe, cpu, a, omega):
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for s in range(1, a.starts + 1):
            path = os.path.join(tmp, f"doc{s}.json")
            with open(path, "w") as f:
                json.dump(boresim_doc(a.ld, omega, a.ntrans, a.nmeas, s), f)
            cmd = ["taskset", "-c", str(cpu), exe, "run", path, "--quiet"]
            t0 = time.perf_counter()
            out = subprocess.run(cmd, check=True, capture_output=True, env={**os.environ, "RAYON_NUM_THREADS": "1"})
            wall = time.perf_counter() - t0
            doc = json.loads(out.stdout)
            sim_s = (a.ntrans + a.nmeas) / doc["excitation_frequency_hz"]
            rows.append(dict(start=s, wall_s=wall, simulated_s=sim_s, wall_per_simulated_s=wall / sim_s,
                             gain=doc["gain"], steps=doc["solver"]["steps"], contacts=doc["solver"]["contacts"]))
    return rows


def run_peer(python, peer, cpu, a, omega):
    cmd = ["taskset", "-c", str(cpu), python, os.path.join(peer, "time_peer.py"), "--omega", str(omega),
           "--starts", str(a.starts), "--ntrans", str(a.ntrans), "--nmeas", str(a.nmeas), "--ld", str(a.ld)]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, env={**os.environ, "NUMBA_NUM_THREADS": "1"})
    return [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--omega", type=float, nargs="+", default=[0.90, 0.98])
    ap.add_argument("--starts", type=int, default=5)
    ap.add_argument("--ld", type=float, default=7)
    ap.add_argument("--ntrans", type=int, default=200)
    ap.add_argument("--nmeas", type=int, default=600)
    ap.add_argument("--boresim", default="target/release/boresim")
    ap.add_argument("--peer", default=os.path.join("..", "shared", "peer"))
    ap.add_argument("--python", default=sys.executable, help="the Python with numpy, scipy, numba, mpmath")
    ap.add_argument("--cpu", type=int, default=1)
    ap.add_argument("--json", help="also write every start's figures here")
    a = ap.parse_args()
    with open("/proc/loadavg") as f:
        load = f.read().split()[:3]
    print(f"L/D {a.ld:g}, {a.ntrans}+{a.nmeas} periods, {a.starts} starts per side, core {a.cpu}, "
          f"load average before: {' '.join(load)}")
    print(f"{'omega':>6} {'peer s/s':>10} {'boresim s/s':>12} {'ratio':>7}  {'peer gain':>16} {'boresim gain':>16}")
    everything = []
    for omega in a.omega:
        peer = run_peer(a.python, a.peer, a.cpu, a, omega)
        ours = run_boresim(a.boresim, a.cpu, a, omega)
        pw = statistics.median(r["wall_per_simulated_s"] for r in peer)
        bw = statistics.median(r["wall_per_simulated_s"] for r in ours)
        pg, pse = mean_se([r["gain"] for r in peer])
        bg, bse = mean_se([r["gain"] for r in ours])
        print(f"{omega:6.3f} {pw:10.4f} {bw:12.4f} {pw / bw:6.1f}x  {pg:8.2f} ± {pse:5.2f} {bg:8.2f} ± {bse:5.2f}",
              flush=True)
        everything.append(dict(omega=omega, peer=peer, boresim=ours, peer_median=pw, boresim_median=bw, ratio=pw / bw))
    with open("/proc/loadavg") as f:
        print(f"load average after: {' '.join(f.read().split()[:3])}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(everything, f, indent=1)


if __name__ == "__main__":
    main()
