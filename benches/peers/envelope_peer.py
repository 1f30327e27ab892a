#!/usr/bin/env python3
"""Envelope peer: ghv's cold solves over the envelope draws against CasADi + IPOPT.

The draws are those of `ghv_guidance::atlas::envelope_scenarios(seed, n)` (SplitMix64, ported
below bit for bit). Each draw is solved three ways:
  (a) ghv.solve(scenario), cold;
  (b) the peer of casadi_peer.py (same model, trapezoidal collocation, IPOPT) from straight-line
      guesses (a few final times), keeping the heaviest converged;
  (c) the peer started from ghv's solution (ghv's family, polished on the peer's grid).
The best known optimum of a draw is the heaviest converged final weight of the three; the
script flags every draw where ghv is more than 0.05 % below it, and exits with status 1 if any
(or if ghv failed on a draw the peer solved).

    python benches/peers/envelope_peer.py [--seeds 1122342,23] [--n 40] [--draws 3,11]
        [--cold-tf 150,200,250] [--out-dir DIR] [--no-jit]

The target (radius, speed, inclination, flight path) is the NLP's parameter with the initial
state, so one compiled solver serves every draw; the alpha bound is set per draw through the
variable bounds. See benches/peers/README.md.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import casadi as ca  # noqa: E402
import numpy as np  # noqa: E402

import casadi_peer as cp  # noqa: E402
import ghv  # noqa: E402

REPO = os.path.dirname(os.path.dirname(HERE))
DRAWS_EXAMPLE = os.path.join(REPO, "target", "release", "examples", "envelope_draws")
TOL_REL = 5e-4  # 0.05 %
TOL_LB = 20.0

# ---------------------------------------------------------------------------------------------
# SplitMix64 (crates/ghv-guidance/src/campaign.rs) and envelope_scenarios (atlas.rs).

MASK64 = (1 << 64) - 1


class SplitMix64:
    def __init__(self, state: int):
        self.state = state & MASK64

    def next_u64(self) -> int:
        self.state = (self.state + 0x9E37_79B9_7F4A_7C15) & MASK64
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58_476D_1CE4_E5B9) & MASK64
        z = ((z ^ (z >> 27)) * 0x94D0_49BB_1331_11EB) & MASK64
        return z ^ (z >> 31)

    def uniform(self) -> float:
        return float(self.next_u64() >> 11) * (1.0 / float(1 << 53))

    def range(self, a: float, b: float) -> float:
        return a + (b - a) * self.uniform()


def envelope_draws(seed: int, n: int):
    """The n draws of envelope_scenarios(seed, n), as plain dicts (same order of draws)."""
    g = SplitMix64(seed)
    out = []
    for k in range(n):
        lat = g.range(-40.0, 55.0)
        lon = g.range(-180.0, 180.0)
        inc = g.range(abs(lat) + 2.0, min(abs(lat) + 50.0, 100.0))
        alt = g.range(60_000.0, 100_000.0)
        speed = g.range(5_000.0, 6_500.0)
        weight = g.range(250_000.0, 300_000.0)
        t_alt = g.range(120_000.0, 200_000.0)
        t_speed = g.range(12_000.0, 17_000.0)
        amax = g.range(7.5, 10.0)
        out.append(
            dict(
                k=k,
                initial=dict(altitude_ft=alt, speed_ft_s=speed, flight_path_deg=0.0,
                             latitude_deg=lat, longitude_deg=lon, weight_lb=weight),
                target=dict(altitude_ft=t_alt, speed_ft_s=t_speed, inclination_deg=inc,
                            flight_path_deg=0.0),
                alpha_max_deg=amax if k % 4 == 3 else None,
            )
        )  # fmt: skip
    return out


def scenario_of_draw(d):
    kw = dict(name=f"envelope #{d['k']}", initial=dict(d["initial"]), target=dict(d["target"]))
    if d["alpha_max_deg"] is not None:
        kw["constraints"] = {"alpha_max_deg": d["alpha_max_deg"]}
    return ghv.Scenario(**kw)


def verify_port(seed: int, n: int, draws):
    """Compares the port with the Rust example's printout of the draws (`--verbose`), every
    number exactly. Returns (checked, mismatches) or None when the example is not built."""
    if not os.path.exists(DRAWS_EXAMPLE):
        return None
    ks = [d["k"] for d in draws]
    r = subprocess.run([DRAWS_EXAMPLE, "--seed", str(seed), "--n", str(n), "--verbose",
                        *map(str, ks)], capture_output=True, text=True, timeout=600)  # fmt: skip
    text = r.stderr
    num = r"(-?[0-9.]+(?:e-?[0-9]+)?)"
    rust = {}
    blocks = re.split(r"^draw (\d+): ", text, flags=re.M)
    for i in range(1, len(blocks) - 1, 2):
        k, body = int(blocks[i]), blocks[i + 1]
        vals = {}
        for key in ("altitude_ft", "speed_ft_s", "latitude_deg", "longitude_deg", "weight_lb",
                    "inclination_deg", "flight_path_deg"):  # fmt: skip
            vals[key] = [float(v) for v in re.findall(key + r": " + num, body)]
        m = re.search(r"alpha_max_deg: (?:Some\(" + num + r"\)|None)", body)
        vals["alpha_max_deg"] = float(m.group(1)) if m and m.group(1) else None
        vals["heading_none"] = "heading_deg: None" in body
        rust[k] = vals
    bad = []
    for d in draws:
        v = rust.get(d["k"])
        i, t = d["initial"], d["target"]
        ours = {
            "altitude_ft": [i["altitude_ft"], t["altitude_ft"]],
            "speed_ft_s": [i["speed_ft_s"], t["speed_ft_s"]],
            "latitude_deg": [i["latitude_deg"]],
            "longitude_deg": [i["longitude_deg"]],
            "weight_lb": [i["weight_lb"]],
            "inclination_deg": [t["inclination_deg"]],
            "flight_path_deg": [0.0, 0.0],
            "alpha_max_deg": d["alpha_max_deg"],
            "heading_none": True,
        }
        if v != ours:
            bad.append(d["k"])
    return len(draws), bad


# ---------------------------------------------------------------------------------------------
# The peer NLP with the target as a parameter.


def terminal(xf, tp):
    """Psi_1..Psi_4 (casadi_peer.terminal) with tp = (rf, vf, inclination, flight path), rad."""
    r, v = xf[0:3], xf[3:6]
    rf, vf, inc, fpa = tp[0], tp[1], tp[2], tp[3]
    h = ca.cross(r, v)
    return ca.vertcat(
        (ca.dot(r, r) - rf * rf) * 0.5,
        (ca.dot(v, v) - vf * vf) * 0.5,
        h[2] - ca.norm_2(h) * ca.cos(inc),
        ca.dot(r, v) - rf * vf * ca.sin(fpa),
    )


def target_params(t):
    return np.array([1.0 + t["altitude_ft"] / cp.R0_FT, t["speed_ft_s"] / cp.SPEED_UNIT_FT_S,
                     t["inclination_deg"] / cp.DEG, t["flight_path_deg"] / cp.DEG])  # fmt: skip


class EnvelopePeer(cp.Peer):
    """casadi_peer.Peer's transcription; parameter p = (x0 (7), rf, vf, inc, fpa)."""

    def __init__(self, m_intervals: int = 100, jit: bool = True):
        self.m = m = m_intervals
        xs, us = ca.SX.sym("x", 7), ca.SX.sym("u", 2)
        f, aux = cp.dynamics(xs, us)
        self.f = ca.Function("f", [xs, us], [f])
        self.aux = ca.Function("aux", [xs, us], [aux])
        x = ca.MX.sym("X", 7, m)
        u = ca.MX.sym("U", 2, m + 1)
        tf = ca.MX.sym("tf")
        p = ca.MX.sym("p", 11)
        xa = ca.horzcat(p[0:7], x)
        fa = self.f.map(m + 1)(xa, u)
        dt = tf / m
        defects = xa[:, 1:] - xa[:, :-1] - 0.5 * dt * (fa[:, 1:] + fa[:, :-1])
        self.n_def = 7 * m
        g = ca.vertcat(ca.vec(defects), terminal(xa[:, m], p[7:11]))
        w = ca.vertcat(ca.vec(x), ca.vec(u), tf)
        nlp = {"x": w, "p": p, "f": -x[6, m - 1], "g": g}
        self.nw = w.numel()
        self.lbg = np.zeros(g.numel())
        self.ubg = np.zeros(g.numel())
        base = dict(cp.IPOPT_COMMON, expand=False, **(cp.JIT if jit else {}))
        t0 = time.perf_counter()
        self.cold = ca.nlpsol("envelope_peer", "ipopt", nlp, base)
        self.build_s = time.perf_counter() - t0

    def bounds(self, alpha_max_deg):
        m = self.m
        lbu = np.tile([cp.ALPHA_MIN, -cp.ROLL_MAX], m + 1)
        ubu = np.tile([alpha_max_deg / cp.DEG, cp.ROLL_MAX], m + 1)
        lbw = np.concatenate([np.full(7 * m, -np.inf), lbu, [cp.TF_MIN]])
        ubw = np.concatenate([np.full(7 * m, np.inf), ubu, [cp.TF_MAX]])
        return lbw, ubw

    def run(self, x0, tp, w0, alpha_max_deg):
        lbw, ubw = self.bounds(alpha_max_deg)
        w0 = np.clip(w0, lbw, ubw)
        t0 = time.perf_counter()
        r = self.cold(x0=w0, p=np.concatenate([x0, tp]), lbx=lbw, ubx=ubw,
                      lbg=self.lbg, ubg=self.ubg)  # fmt: skip
        wall = time.perf_counter() - t0
        st = self.cold.stats()
        sol = {
            "w": np.array(r["x"]).ravel(),
            "x0": np.array(x0, dtype=float),
            "ok": bool(st["success"]),
            "status": st["return_status"],
            "iters": int(st["iter_count"]),
            "wall_s": wall,
        }
        sol["weight"], sol["tf_s"] = self.final(sol)
        _, u, _ = self.unpack(sol["w"], sol["x0"])
        sol["alpha_max_deg"] = float(np.max(u[0])) * cp.DEG
        sol["alpha_min_deg"] = float(np.min(u[0])) * cp.DEG
        sol["roll_absmax_deg"] = float(np.max(np.abs(u[1]))) * cp.DEG
        # IPOPT relaxes each bound b by bound_relax_factor (1e-8) max(1, |b|) and does not move
        # the result back (honor_original_bounds is "no" in 3.14): allow twice that.
        amax = ubw[7 * self.m]
        viol = max((float(np.max(u[0])) - amax) / max(1.0, abs(amax)),
                   cp.ALPHA_MIN - float(np.min(u[0])),
                   (float(np.max(np.abs(u[1]))) - cp.ROLL_MAX) / cp.ROLL_MAX)  # fmt: skip
        sol["bound_viol"] = max(viol, 0.0)
        sol["alpha_ok"] = viol <= 2e-8
        return sol

    def straight_guess(self, x0, t, tf_guess_s=200.0, mf_guess=0.85, alpha_deg=3.0):
        """casadi_peer.Peer.straight_guess towards the draw's target t."""
        m = self.m
        r0, v0 = x0[0:3], x0[3:6]
        up0, _, _ = cp.local_axes(r0)
        horiz = v0 - up0 * np.dot(v0, up0)
        t_hat = horiz / np.linalg.norm(horiz)
        rad0, radf = np.linalg.norm(r0), 1.0 + t["altitude_ft"] / cp.R0_FT
        s0, sf = np.linalg.norm(v0), t["speed_ft_s"] / cp.SPEED_UNIT_FT_S
        g0 = math.asin(np.dot(r0, v0) / (rad0 * s0))
        gf = t["flight_path_deg"] / cp.DEG
        tf = tf_guess_s / cp.TIME_UNIT_S
        theta_f = 0.5 * (s0 + sf) * tf / (0.5 * (rad0 + radf))
        xs = np.zeros((7, m + 1))
        for k in range(m + 1):
            c = k / m
            rad, th = rad0 + c * (radf - rad0), c * theta_f
            s, g = s0 + c * (sf - s0), (1.0 - c) * g0 + c * gf
            up = math.cos(th) * up0 + math.sin(th) * t_hat
            fwd = -math.sin(th) * up0 + math.cos(th) * t_hat
            xs[0:3, k] = rad * up
            xs[3:6, k] = s * (math.sin(g) * up + math.cos(g) * fwd)
            xs[6, k] = x0[6] + c * (mf_guess * x0[6] - x0[6])
        us = np.tile([[alpha_deg / cp.DEG], [0.0]], (1, m + 1))
        return self.pack(xs, us, tf)

    def guess_of_ghv(self, gsol, x0):
        """ghv's solution (states rebuilt from its histories) on the peer's uniform grid: linear
        interpolation in time, roll unwrapped, then wrapped into [-180, 180] deg."""
        xg, ug, _ = cp.ghv_nodes_state(gsol)
        tg = np.asarray(gsol.histories["time_s"], float)
        tf = float(gsol.final_time_s)
        tn = np.linspace(0.0, tf, self.m + 1)
        xs = np.array([np.interp(tn, tg, row) for row in xg])
        xs[:, 0] = x0
        roll = np.interp(tn, tg, np.unwrap(ug[1]))
        roll = (roll + math.pi) % (2.0 * math.pi) - math.pi
        us = np.array([np.interp(tn, tg, ug[0]), roll])
        return self.pack(xs, us, tf / cp.TIME_UNIT_S), int(tg.size)

    def terminal_error(self, sol, t):
        x, _, _ = self.unpack(sol["w"], sol["x0"])
        r, v = x[0:3, -1], x[3:6, -1]
        h = np.cross(r, v)
        return (
            (np.linalg.norm(r) - 1.0) * cp.R0_FT - t["altitude_ft"],
            np.linalg.norm(v) * cp.SPEED_UNIT_FT_S - t["speed_ft_s"],
            math.acos(h[2] / np.linalg.norm(h)) * cp.DEG - t["inclination_deg"],
            math.asin(np.dot(r, v) / (np.linalg.norm(r) * np.linalg.norm(v))) * cp.DEG
            - t["flight_path_deg"],
        )


def terminal_ok(e):
    return abs(e[0]) < 1.0 and abs(e[1]) < 0.1 and abs(e[2]) < 1e-3 and abs(e[3]) < 1e-3


# ---------------------------------------------------------------------------------------------
# One draw.


def solve_draw(peer: EnvelopePeer, seed, d, cold_tfs):
    sc = scenario_of_draw(d)
    ini, tgt = d["initial"], d["target"]
    amax = d["alpha_max_deg"] if d["alpha_max_deg"] is not None else 21.0
    rec = dict(seed=seed, k=d["k"], amax=amax, bounded=d["alpha_max_deg"] is not None)
    t0 = time.perf_counter()
    try:
        g = ghv.solve(sc)
        rec["g_ms"] = (time.perf_counter() - t0) * 1e3
        rec.update(g_ok=bool(g.converged), g_w=float(g.final_weight_lb),
                   g_it=int(g.newton_iterations), g_start=g.start, g_err=None,
                   g_tf=float(g.final_time_s), g_M=int(g.intervals),
                   g_amax=float(g.max_alpha_deg), g_amin=float(g.min_alpha_deg))  # fmt: skip
        rec["g_terr"] = (
            g.final_altitude_ft - tgt["altitude_ft"],
            g.final_inertial_speed_ft_s - tgt["speed_ft_s"],
            g.final_inclination_deg - tgt["inclination_deg"],
            g.final_flight_path_deg - tgt["flight_path_deg"],
        )
    except Exception as e:  # a ghv.ConvergenceError, InfeasibleError, ...
        rec["g_ms"] = (time.perf_counter() - t0) * 1e3
        g = None
        rec.update(g_ok=False, g_w=None, g_it=getattr(e, "iterations", None), g_start="",
                   g_err=f"{type(e).__name__}: {e}", g_tf=None, g_M=None)  # fmt: skip

    hdg = cp.launch_azimuth_deg(tgt["inclination_deg"], ini["latitude_deg"])
    x0_sc = cp.eci_state(ini["altitude_ft"], ini["speed_ft_s"], 0.0, hdg, ini["latitude_deg"],
                         ini["longitude_deg"], ini["weight_lb"])  # fmt: skip
    if g is not None:
        xg, _, _ = cp.ghv_nodes_state(g)
        x0 = xg[:, 0].copy()
        rec["x0_diff"] = float(np.max(np.abs(x0 - x0_sc)))
    else:
        x0 = x0_sc
        rec["x0_diff"] = None
    tp = target_params(tgt)

    # (b) cold from straight lines
    colds = []
    for tf_s in cold_tfs:
        s = peer.run(x0, tp, peer.straight_guess(x0, tgt, tf_guess_s=tf_s), amax)
        s["tf_guess"] = tf_s
        s["terr"] = peer.terminal_error(s, tgt)
        colds.append(s)
    rec["colds"] = colds
    good = [s for s in colds if s["ok"]]
    rec["cold"] = max(good, key=lambda s: s["weight"]) if good else None

    # (c) from ghv's solution
    rec["polish"] = None
    if g is not None:
        w0, rec["g_nodes"] = peer.guess_of_ghv(g, x0)
        s = peer.run(x0, tp, w0, amax)
        s["terr"] = peer.terminal_error(s, tgt)
        rec["polish"] = s

    cands = []
    if rec["g_ok"]:
        cands.append((rec["g_w"], "ghv"))
    if rec["cold"] is not None:
        cands.append((rec["cold"]["weight"], f"peer cold tf {rec['cold']['tf_guess']:.0f} s"))
    if rec["polish"] is not None and rec["polish"]["ok"]:
        cands.append((rec["polish"]["weight"], "peer from ghv"))
    rec["best"], rec["best_by"] = max(cands) if cands else (None, "")

    flags = []
    if not rec["g_ok"]:
        flags.append("GHV-FAIL")
    if rec["g_ok"] and rec["best"] is not None:
        d_lb = rec["g_w"] - rec["best"]
        rec["d_lb"], rec["d_pct"] = d_lb, 100.0 * d_lb / rec["best"]
        rec["lighter"] = -d_lb > TOL_REL * rec["best"]
        rec["lighter20"] = -d_lb > TOL_LB
        if rec["lighter"]:
            flags.append("LIGHTER")
        elif rec["lighter20"]:
            flags.append("20LB")
        if rec["g_amax"] > amax + 1e-6 or rec["g_amin"] < -3.0 - 1e-6:
            flags.append("GHV-ALPHA")
        if not terminal_ok(rec["g_terr"]):
            flags.append("GHV-TERM")
    else:
        rec["d_lb"] = rec["d_pct"] = None
        rec["lighter"] = rec["lighter20"] = False
    if rec["cold"] is None:
        flags.append("COLD-FAIL")
    if rec["polish"] is not None and not rec["polish"]["ok"]:
        flags.append("POLISH-FAIL")
    cp_ok = rec["cold"] is not None and rec["polish"] is not None and rec["polish"]["ok"]
    if cp_ok:
        dcp = rec["cold"]["weight"] - rec["polish"]["weight"]
        rec["cp_lb"], rec["cp_pct"] = dcp, 100.0 * dcp / rec["polish"]["weight"]
        if dcp > TOL_REL * rec["polish"]["weight"]:
            flags.append("FAMILY")  # the straight line found a heavier family than ghv's
    else:
        rec["cp_lb"] = rec["cp_pct"] = None
    for s in colds + ([rec["polish"]] if rec["polish"] is not None else []):
        if s["ok"] and (not terminal_ok(s["terr"]) or not s["alpha_ok"]):
            flags.append("PEER-TERM/ALPHA")
            break
    if rec["polish"] is not None and rec["polish"]["ok"] and rec["g_ok"]:
        if abs(rec["polish"]["weight"] - rec["g_w"]) > TOL_REL * rec["g_w"]:
            flags.append("DRIFT")  # the peer left ghv's family when started on it
    rec["flags"] = flags
    return rec


# ---------------------------------------------------------------------------------------------
# Output.

HDR = (f"{'seed':>8} {'draw':>4} {'amax':>5} {'ghv lb':>10} {'its':>4} {'ghv ms':>7} "
       f"{'cold lb':>10} {'tf0':>4} {'cold ms':>8} {'polish lb':>10} {'it':>3} "
       f"{'ghv-best':>9} {'%':>8} {'cold-pol':>9} {'%':>8}  flags")  # fmt: skip


def fmt(x, spec, width):
    return f"{x:{width}{spec}}" if x is not None else f"{'-':>{width}}"


def row(r):
    c, p = r["cold"], r["polish"]
    cold_ms = sum(s["wall_s"] for s in r["colds"]) * 1e3
    return (f"{r['seed']:>8} {r['k']:>4} {r['amax']:5.2f} {fmt(r['g_w'], '.1f', 10)} "
            f"{fmt(r['g_it'], 'd', 4)} {r['g_ms']:7.1f} "
            f"{fmt(c and c['weight'], '.1f', 10)} {fmt(c and c['tf_guess'], '.0f', 4)} {cold_ms:8.1f} "
            f"{fmt(p['weight'] if p and p['ok'] else None, '.1f', 10)} {fmt(p and p['iters'], 'd', 3)} "
            f"{fmt(r['d_lb'], '.1f', 9)} {fmt(r['d_pct'], '.4f', 8)} "
            f"{fmt(r['cp_lb'], '.1f', 9)} {fmt(r['cp_pct'], '.4f', 8)}  {' '.join(r['flags'])}")  # fmt: skip


def details(r):
    out = [f"  seed {r['seed']} draw {r['k']}: ghv {r['g_start'] or r['g_err']}"
           + (f" [M = {r['g_M']}, {r['g_nodes']} nodes, tf {r['g_tf']:.2f} s]" if r["g_ok"] else "")]
    for s in r["colds"]:
        e = s["terr"]
        out.append(f"    cold tf0 {s['tf_guess']:.0f} s: {s['status']}, {s['iters']} it, "
                   f"{s['wall_s'] * 1e3:.1f} ms, {s['weight']:.1f} lb, tf {s['tf_s']:.2f} s, "
                   f"alpha {s['alpha_min_deg']:.2f}..{s['alpha_max_deg']:.2f} deg, "
                   f"|roll| <= {s['roll_absmax_deg']:.1f} deg, terminal errors {e[0]:.1e} ft "
                   f"{e[1]:.1e} ft/s {e[2]:.1e} deg {e[3]:.1e} deg")  # fmt: skip
    s = r["polish"]
    if s is not None:
        e = s["terr"]
        out.append(f"    from ghv: {s['status']}, {s['iters']} it, {s['wall_s'] * 1e3:.1f} ms, "
                   f"{s['weight']:.1f} lb, tf {s['tf_s']:.2f} s, alpha "
                   f"{s['alpha_min_deg']:.2f}..{s['alpha_max_deg']:.2f} deg, |roll| <= "
                   f"{s['roll_absmax_deg']:.1f} deg, terminal errors {e[0]:.1e} ft {e[1]:.1e} ft/s "
                   f"{e[2]:.1e} deg {e[3]:.1e} deg")  # fmt: skip
    return out


def summary(recs, label):
    lines = [f"Summary ({label}): {len(recs)} draws"]
    g_ok = [r for r in recs if r["g_ok"]]
    agree = [r for r in g_ok if r["best"] is not None and not r["lighter"]]
    lines.append(f"  ghv converged on {len(g_ok)}/{len(recs)}; within 0.05 % of the best known on "
                 f"{len(agree)}/{len(recs)}")  # fmt: skip
    lighter = [r for r in recs if r["lighter"]]
    l20 = [r for r in recs if r["lighter20"] or r["lighter"]]
    lines.append(f"  ghv more than 0.05 % below the best known: {len(lighter)}; more than 20 lb "
                 f"below: {len(l20)}")  # fmt: skip
    for r in l20:
        lines.append(f"    seed {r['seed']} draw {r['k']}: ghv {r['g_w']:.1f} lb, best "
                     f"{r['best']:.1f} lb ({r['best_by']}), {r['d_lb']:.1f} lb {r['d_pct']:.4f} %; "
                     f"ghv start: {r['g_start']}")  # fmt: skip
    for r in recs:
        if not r["g_ok"]:
            lines.append(f"    seed {r['seed']} draw {r['k']}: ghv failed ({r['g_err']}); best "
                         f"{fmt(r['best'], '.1f', 0)} lb ({r['best_by'] or 'nothing converged'})")
    fam = [r for r in recs if "FAMILY" in r["flags"]]
    lines.append(f"  peer cold heavier than the peer from ghv's solution by > 0.05 %: {len(fam)}"
                 + "".join(f"\n    seed {r['seed']} draw {r['k']}: cold {r['cold']['weight']:.1f}, "
                           f"from ghv {r['polish']['weight']:.1f} lb" for r in fam))  # fmt: skip
    pf = [r for r in recs if "POLISH-FAIL" in r["flags"]]
    lines.append(f"  peer from ghv's solution not converged: {len(pf)}"
                 + "".join(f"\n    seed {r['seed']} draw {r['k']}: {r['polish']['status']}"
                           for r in pf))  # fmt: skip
    cf = [r for r in recs if "COLD-FAIL" in r["flags"]]
    lines.append(f"  no straight-line start converged: {len(cf)}"
                 + ("" if not cf else " (draws " + ", ".join(f"{r['seed']}:{r['k']}" for r in cf) + ")"))
    other = [r for r in recs if set(r["flags"]) & {"DRIFT", "GHV-ALPHA", "GHV-TERM", "PEER-TERM/ALPHA"}]
    lines.append(f"  other flags (DRIFT, GHV-ALPHA, GHV-TERM, PEER-TERM/ALPHA): {len(other)}"
                 + "".join(f"\n    seed {r['seed']} draw {r['k']}: {' '.join(r['flags'])}"
                           for r in other))  # fmt: skip
    peer_sols = [s for r in recs for s in r["colds"] + ([r["polish"]] if r["polish"] else [])
                 if s["ok"]]  # fmt: skip
    if peer_sols:
        te = np.max(np.abs(np.array([s["terr"] for s in peer_sols])), axis=0)
        lines.append(f"  converged peer solves ({len(peer_sols)}): max |terminal error| {te[0]:.1e} ft, "
                     f"{te[1]:.1e} ft/s, {te[2]:.1e} deg, {te[3]:.1e} deg; max bound excess "
                     f"{max(s['bound_viol'] for s in peer_sols):.1e} (relative, alpha and roll)")  # fmt: skip
    d = [r["d_lb"] for r in g_ok if r["d_lb"] is not None]
    if d:
        w = min(g_ok, key=lambda r: r["d_lb"] if r["d_lb"] is not None else 0.0)
        lines.append(f"  ghv - best known: median {statistics.median(d):.1f} lb, worst "
                     f"{w['d_lb']:.1f} lb ({w['d_pct']:.4f} %, seed {w['seed']} draw {w['k']})")
    gp = [r["g_w"] - r["polish"]["weight"] for r in g_ok if r["polish"] and r["polish"]["ok"]]
    if gp:
        lines.append(f"  ghv - peer from ghv (discretization): median {statistics.median(gp):.1f} lb, "
                     f"range {min(gp):.1f} .. {max(gp):.1f} lb")  # fmt: skip
    cps = [r["cp_pct"] for r in recs if r["cp_pct"] is not None]
    if cps:
        lines.append(f"  peer cold - peer from ghv: worst {max(cps):.4f} %, "
                     f"{sum(1 for c in cps if c < -TOL_REL * 100)} draws with cold > 0.05 % lighter")
    single = [s["wall_s"] * 1e3 for r in recs for s in r["colds"]]
    single_ok = [s["wall_s"] * 1e3 for r in recs for s in r["colds"] if s["ok"]]
    per_draw = [sum(s["wall_s"] for s in r["colds"]) * 1e3 for r in recs]
    pol = [r["polish"]["wall_s"] * 1e3 for r in recs if r["polish"]]
    pol_it = [r["polish"]["iters"] for r in recs if r["polish"]]
    gms = [r["g_ms"] for r in recs]
    if single:
        lines.append(f"  peer cold solve (one start): median {statistics.median(single):.1f} ms, max "
                     f"{max(single):.1f} ms over {len(single)}"
                     + (f" (converged ones: median {statistics.median(single_ok):.1f}, max "
                        f"{max(single_ok):.1f} ms)" if single_ok else ""))  # fmt: skip
        lines.append(f"  peer cold, all starts of a draw: median {statistics.median(per_draw):.1f} ms, "
                     f"max {max(per_draw):.1f} ms")  # fmt: skip
    if pol:
        lines.append(f"  peer from ghv: median {statistics.median(pol):.1f} ms "
                     f"({statistics.median(pol_it):.0f} it), max {max(pol):.1f} ms ({max(pol_it)} it)")
    lines.append(f"  ghv.solve: median {statistics.median(gms):.1f} ms, max {max(gms):.1f} ms")
    return lines, len(lighter) + sum(1 for r in recs if not r["g_ok"] and r["best"] is not None)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", default="1122342", help="comma-separated seeds")
    ap.add_argument("--n", type=int, default=40, help="draws per seed")
    ap.add_argument("--draws", default="", help="comma-separated draw indices (default: all)")
    ap.add_argument("--cold-tf", default="150,200,250", help="straight-line final times (s)")
    ap.add_argument("--intervals", type=int, default=100)
    ap.add_argument("--out-dir", default="", help="also write DIR/peer_<seed>.txt per seed")
    ap.add_argument("--no-verify", action="store_true", help="skip the check against the Rust draws")
    ap.add_argument("--no-jit", action="store_true", help="CasADi's virtual machine instead")
    args = ap.parse_args()
    seeds = [int(s, 0) for s in args.seeds.split(",") if s]
    pick = {int(k) for k in args.draws.split(",") if k}
    cold_tfs = [float(t) for t in args.cold_tf.split(",") if t]

    head = [f"casadi {ca.__version__}, ghv {ghv.__version__}, numpy {np.__version__}, "
            f"python {sys.version.split()[0]}"]  # fmt: skip
    peer = EnvelopePeer(args.intervals, jit=not args.no_jit)
    head.append(f"Peer NLP: {peer.nw} variables, {peer.lbg.size} equality constraints "
                f"(trapezoidal, M = {peer.m}), parameters x0 and the target; building the solver "
                f"(JIT: {not args.no_jit}) took {peer.build_s:.1f} s")  # fmt: skip
    head.append(f"Straight-line starts: tf0 = {', '.join(f'{t:.0f}' for t in cold_tfs)} s, "
                "alpha 3 deg, roll 0, final mass 0.85 m0; best known = heaviest converged of ghv, "
                "the peer's cold starts and the peer from ghv's solution")  # fmt: skip
    for h in head:
        print(h, flush=True)

    all_recs, bad_total, x0_printed = [], 0, False
    for seed in seeds:
        draws = [d for d in envelope_draws(seed, args.n) if not pick or d["k"] in pick]
        lines = []

        def out(s=""):
            print(s, flush=True)
            lines.append(s)

        out()
        out(f"== seed {seed}: {len(draws)} of {args.n} draws")
        if not args.no_verify:
            v = verify_port(seed, args.n, draws)
            if v is None:
                out(f"  port check skipped ({DRAWS_EXAMPLE} not built)")
            else:
                nchk, bad = v
                out(f"  port check against envelope_draws --verbose: {nchk - len(bad)}/{nchk} draws "
                    f"identical to all digits" + (f"; MISMATCH at {bad}" if bad else ""))  # fmt: skip
                bad_total += len(bad)
        out(HDR)
        out("-" * len(HDR))
        recs = []
        for d in draws:
            r = solve_draw(peer, seed, d, cold_tfs)
            recs.append(r)
            if not x0_printed and r["x0_diff"] is not None:
                out(f"  (initial state: ghv's node 0 vs the scenario's ECI state with the launch "
                    f"azimuth, max |diff| {r['x0_diff']:.1e})")  # fmt: skip
                x0_printed = True
            out(row(r))
        out()
        out("Details (each peer solve: IPOPT status, iterations, wall time, weight, alpha range):")
        for r in recs:
            for s in details(r):
                out(s)
        xd = [r["x0_diff"] for r in recs if r["x0_diff"] is not None]
        if xd:
            out(f"Initial state, ghv's node 0 vs the scenario's: max |diff| {max(xd):.1e} over {len(xd)} draws")
        sl, nbad = summary(recs, f"seed {seed}")
        for s in sl:
            out(s)
        bad_total += nbad
        all_recs += recs
        if args.out_dir:
            os.makedirs(args.out_dir, exist_ok=True)
            with open(os.path.join(args.out_dir, f"peer_{seed}.txt"), "w") as fh:
                fh.write("\n".join(head + lines) + "\n")

    if len(seeds) > 1:
        print()
        sl, _ = summary(all_recs, f"all {len(seeds)} seeds")
        for s in sl:
            print(s)
    print("result: " + ("ghv within 0.05 % of the best known on every draw"
                        if bad_total == 0 else f"FAILED ({bad_total} draws, see above)"))  # fmt: skip
    return 0 if bad_total == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
