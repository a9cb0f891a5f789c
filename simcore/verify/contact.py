"""Verification group "contact": the engine against contact mechanics theory.

Every case runs the real engine (``Simulation``) and compares one number with its value
from theory, computed here independently of the engine's code:

- Hertz impact (sphere on a rigid-ish plane, and two identical spheres): peak force
  F_max = 4/3 E* sqrt(R*) d_max^(3/2) and contact duration t_c = 2.9432 d_max / v with
  d_max = (15 m* v^2 / (16 E* sqrt(R*)))^(2/5) (Johnson, Contact Mechanics, 1985, sec.
  11.4; the constant is 2 int_0^1 (1 - x^(5/2))^(-1/2) dx = 0.8 B(2/5, 1/2)). Materials of
  Chung & Ooi (2011, Granular Matter 13:643) Test 1 (glass spheres) and Test 2 (aluminium
  alloy sphere on a plane); tolerance 2 %.
- Restitution: the rebound/impact speed ratio of a wall impact equals the pair's e for
  impact speeds 0.1, 1 and 10 m/s (linear: seed 000 soybean on steel, 1 %; Hertz-Mindlin:
  seed 003 filled grain on steel, 3 %).
- Oblique impact, Chung & Ooi (2011) Test 4 (aluminium oxide sphere, R = 2.5 mm,
  |v| = 3.9 m/s, mu = 0.092, e = 0.98) at incidence angles where the sphere slides
  throughout the contact (tan(theta) > 7/2 mu (1 + e)): rigid-body impulse theory gives
  the tangential restitution e_t = 1 - mu (1 + e) / tan(theta) and the rebound spin
  omega = 5 mu (1 + e) v_n / (2 R), the values C&O's codes converge on in that regime.
- A sphere launched sliding on a plane ends rolling at 5/7 of its speed (angular momentum
  about the contact point is conserved; I = 2/5 m r^2).
- Terminal velocity under quadratic drag with a fixed C_d (simcore.air):
  v(t) = v_t tanh(g t / v_t), v_t = sqrt(2 m g / (rho_air C_d pi r^2)); 1 %.
- Energy drift: two spheres bouncing elastically (e = 1, no friction) between two walls,
  1000+ collisions (particle-particle and particle-wall); |dE/E| < 0.1 %.
- Rolling friction (constant directional torque): a sphere holds on an incline while
  tan(theta) <= mu_r and above it rolls at a = g (sin - mu_r cos) / (1 + I/(m a_c^2)).
- A poured heap's angle of repose grows with rolling friction and is at least atan(mu_r)
  (see ``case_heap``: bounds, not a published number).
"""

from __future__ import annotations

import math

import numpy as np

from simcore.materials import Material, MaterialTable, PairInteraction, preset
from simcore.simulation import Simulation
from simcore.verify.base import Case, relative_case
from simcore.walls import Plane

HERTZ_TC = 0.8 * math.gamma(0.4) * math.gamma(0.5) / math.gamma(0.9)  # t_c v / d_max = 2.9432


_case = relative_case


def _table(name, mats, pairs) -> MaterialTable:
    return MaterialTable(tuple(mats), {k: PairInteraction(*v) for k, v in pairs.items()}, name)


def hertz_theory(e_star, r_eff, m_eff, v):
    """(peak overlap m, peak force N, contact duration s) of an elastic Hertz impact at v."""
    d_max = (15.0 * m_eff * v * v / (16.0 * e_star * math.sqrt(r_eff))) ** 0.4
    return d_max, 4.0 / 3.0 * e_star * math.sqrt(r_eff) * d_max ** 1.5, HERTZ_TC * d_max / v


def _track(sim, overlap_of, max_steps):
    """Step one at a time through one contact: (peak force N, contact duration s)."""
    ov_prev, t_prev = overlap_of(), sim.time
    start = end = None
    peak = 0.0
    for _ in range(max_steps):
        sim.step()
        ov, t = overlap_of(), sim.time
        peak = max(peak, float(np.max(sim.state.contact_force[: sim.state.n])))
        if start is None and ov > 0 >= ov_prev:
            start = t_prev + (t - t_prev) * (-ov_prev) / (ov - ov_prev)
        if start is not None and ov <= 0 < ov_prev:
            end = t_prev + (t - t_prev) * ov_prev / (ov_prev - ov)
            return peak, end - start
        ov_prev, t_prev = ov, t
    raise RuntimeError("contact did not end")


def _elastic_pair(a: Material, b: Material) -> float:
    """E* of Hertz's theory; the checks' materials all carry elastic constants."""
    if a.poisson_ratio is None or b.poisson_ratio is None:
        raise ValueError(f"E* of {a.name} and {b.name} needs both Poisson ratios")
    return 1.0 / ((1 - a.poisson_ratio ** 2) / a.youngs_modulus + (1 - b.poisson_ratio ** 2) / b.youngs_modulus)


def case_hertz_wall() -> list[Case]:
    """Chung & Ooi Test 2: aluminium alloy sphere (E 70 GPa, nu 0.33, 2700 kg/m^3, R 0.1 m)
    at 0.2 m/s on a plane 1000 times stiffer, elastic."""
    sphere = Material("al_alloy", 2700, 7.0e10 / 2.66, 0.33)
    wall = Material("rigid", 2700, 7.0e13 / 2.66, 0.33)
    tab = _table("chung_ooi_test2", [sphere, wall],
                 {("al_alloy", "rigid"): (1.0, 0.0), ("al_alloy", "al_alloy"): (1.0, 0.0)})
    r, v = 0.1, 0.2
    sim = Simulation(tab, gravity=(0, 0, 0))
    sim.add_wall(Plane((0, 0, 0), (0, 0, 1), material="rigid"))
    sim.add_particles([[0, 0, r + 0.25 * v * 1e-4]], r, "al_alloy", vel=[[0, 0, -v]])
    m = 2700 * 4 / 3 * math.pi * r ** 3
    _, f_th, tc_th = hertz_theory(_elastic_pair(sphere, wall), r, m, v)
    peak, tc = _track(sim, lambda: r - sim.state.pos[0, 2], 10000)
    rebound = sim.state.vel[0, 2] / v
    return [_case("hertz_wall_peak_force_N", f_th, peak, 0.02), _case("hertz_wall_contact_time_s", tc_th, tc, 0.02),
            _case("hertz_wall_elastic_rebound_ratio", 1.0, rebound, 0.01)]


def case_hertz_pair() -> list[Case]:
    """Chung & Ooi Test 1 materials: two glass spheres (E 48 GPa, nu 0.20, 2800 kg/m^3,
    R 0.01 m) closing at 10 m/s (5 m/s each), elastic."""
    glass = Material("glass", 2800, 4.8e10 / 2.4, 0.20)
    tab = _table("chung_ooi_test1", [glass], {("glass", "glass"): (1.0, 0.0)})
    r, v = 0.01, 10.0
    sim = Simulation(tab, gravity=(0, 0, 0))
    gap = 0.5 * v * sim_dt_guess(glass, r)
    sim.add_particles([[-(r + gap), 0, 0], [r + gap, 0, 0]], r, "glass", vel=[[v / 2, 0, 0], [-v / 2, 0, 0]])
    m = 2800 * 4 / 3 * math.pi * r ** 3
    _, f_th, tc_th = hertz_theory(_elastic_pair(glass, glass), r / 2, m / 2, v)
    st = sim.state
    peak, tc = _track(sim, lambda: 2 * r - (st.pos[1, 0] - st.pos[0, 0]), 10000)
    momentum = abs(st.mass[0] * st.vel[0, 0] + st.mass[1] * st.vel[1, 0]) / (m * v / 2)
    return [_case("hertz_pair_peak_force_N", f_th, peak, 0.02), _case("hertz_pair_contact_time_s", tc_th, tc, 0.02),
            _case("hertz_pair_rebound_speed_m_s", v / 2, -st.vel[0, 0], 0.01),
            Case("hertz_pair_momentum_residual", 0.0, float(momentum), float(momentum), 1e-12, bool(momentum <= 1e-12))]


def sim_dt_guess(mat: Material, r: float) -> float:
    return 0.2 * mat.rayleigh_time(r)


def _restitution(tab, model, species, wall_mat, r, v, dt_fraction=None) -> float:
    sim = Simulation(tab, model=model, gravity=(0, 0, 0), dt_fraction=dt_fraction)
    sim.add_wall(Plane((0, 0, 0), (0, 0, 1), material=wall_mat))
    sim.add_particles([[0, 0, r]], r, species, vel=[[0, 0, -v]])
    st = sim.state
    sim.step()
    # run until the sphere is clear of the wall again, in blocks
    for _ in range(1000):
        sim.step(50)
        if st.pos[0, 2] > r and st.vel[0, 2] > 0:
            break
    return st.vel[0, 2] / v


def case_restitution() -> list[Case]:
    out = []
    from simcore.materials import SOYBEAN_RADIUS
    soy = preset("seed000")
    for v in (0.1, 1.0, 10.0):
        e = _restitution(soy, "linear", "soybean", "steel", SOYBEAN_RADIUS, v)
        out.append(_case(f"restitution_linear_soybean_steel_v{v:g}", soy.pair("soybean", "steel").restitution, e, 0.01))
    rice = preset("seed003")
    for v in (0.1, 1.0, 10.0):
        e = _restitution(rice, "hertz_mindlin", "filled_grain", "steel", 1.5e-3, v, dt_fraction=0.1)
        out.append(_case(f"restitution_hertz_filled_grain_steel_v{v:g}_dt10pctTR",
                         rice.pair("filled_grain", "steel").restitution,
                         e, 0.03))
    return out


def case_oblique() -> list[Case]:
    """Chung & Ooi Test 4 in the gross-sliding regime."""
    oxide = Material("al_oxide", 4000, 3.8e11 / 2.46, 0.23)
    wall = Material("rigid", 4000, 3.8e14 / 2.46, 0.23)
    mu, e, r, speed = 0.092, 0.98, 0.0025, 3.9
    tab = _table("chung_ooi_test4", [oxide, wall], {("al_oxide", "rigid"): (e, mu), ("al_oxide", "al_oxide"): (e, mu)})
    out = []
    for angle in (45.0, 60.0, 80.0):
        th = math.radians(angle)
        vn, vt = speed * math.cos(th), speed * math.sin(th)
        sim = Simulation(tab, gravity=(0, 0, 0), dt_fraction=0.05)
        sim.add_wall(Plane((0, 0, 0), (0, 0, 1), material="rigid"))
        sim.add_particles([[0, 0, r + 1e-7]], r, "al_oxide", vel=[[vt, 0, -vn]])
        st = sim.state
        for _ in range(1000):
            sim.step(20)
            if st.pos[0, 2] > r + 1e-7 and st.vel[0, 2] > 0:
                break
        out.append(_case(f"oblique_tangential_restitution_{angle:g}deg", 1 - mu * (1 + e) / math.tan(th),
                         st.vel[0, 0] / vt, 0.02))
        out.append(_case(f"oblique_rebound_spin_rad_s_{angle:g}deg", 5 * mu * (1 + e) * vn / (2 * r),
                         st.omega[0, 1], 0.02))
    return out


def case_rolling() -> list[Case]:
    """A steel sphere (r 5 mm) launched at 1 m/s without spin on a steel plane, mu 0.3."""
    steel = Material("steel", 7800, 7.992e10, 0.29)
    tab = _table("rolling", [steel], {("steel", "steel"): (0.5, 0.3, 0.0)})
    r, v0 = 5e-3, 1.0
    sim = Simulation(tab, gravity=(0, 0, -9.81))
    sim.add_wall(Plane((0, 0, 0), (0, 0, 1), material="steel"))
    m = 7800 * 4 / 3 * math.pi * r ** 3
    e_star = _elastic_pair(steel, steel)
    d_eq = (m * 9.81 / (4 / 3 * e_star * math.sqrt(r))) ** (2 / 3)
    sim.add_particles([[0, 0, r - d_eq]], r, "steel", vel=[[v0, 0, 0]])
    t_slide = 2 * v0 / (7 * 0.3 * 9.81)
    sim.run(2.0 * t_slide)
    st = sim.state
    return [_case("sliding_to_rolling_speed_ratio", 5 / 7, st.vel[0, 0] / v0, 0.005),
            _case("rolling_without_slip_omega_r_over_v", 1.0, st.omega[0, 1] * (r - d_eq) / st.vel[0, 0], 0.005)]


def case_terminal_velocity() -> list[Case]:
    from simcore.air import DragLaw, UniformAir

    rice = preset("seed003")
    r, rho_air, cd = 1.5e-3, 1.205, 0.44
    m = 1380 * 4 / 3 * math.pi * r ** 3
    v_t = math.sqrt(2 * m * 9.81 / (rho_air * cd * math.pi * r * r))
    sim = Simulation(rice, gravity=(0, 0, -9.81), sample_interval=0.05)
    sim.set_air(UniformAir((0.0, 0.0, 0.0), DragLaw(rho_air=rho_air, cd_law="fixed", cd_fixed=cd)))
    sim.add_particles([[0, 0, 0]], r, "filled_grain")
    sim.run(1.0 * v_t / 9.81)
    v1 = -sim.state.vel[0, 2]
    t1 = sim.time
    sim.run(4.0 * v_t / 9.81)
    return [_case("drag_fall_speed_at_1_tau_m_s", v_t * math.tanh(9.81 * t1 / v_t), v1, 0.01),
            _case("terminal_velocity_m_s", v_t, -sim.state.vel[0, 2], 0.01)]


def case_energy() -> list[Case]:
    """Two glass spheres (Chung & Ooi Test 1 material, r 10 mm) bouncing at 2 m/s between
    two walls 42 mm apart, elastic, frictionless, dt = 10 % of the Rayleigh time: 3
    collisions per period (one sphere-sphere, two sphere-wall); E after 1002 collisions."""
    glass = Material("glass", 2800, 4.8e10 / 2.4, 0.20)
    tab = _table("elastic", [glass], {("glass", "glass"): (1.0, 0.0)})
    r, v, L = 0.01, 2.0, 0.042
    sim = Simulation(tab, gravity=(0, 0, 0), sample_interval=0.01, dt_fraction=0.1)
    sim.add_wall(Plane((0, 0, 0), (1, 0, 0), material="glass"))
    sim.add_wall(Plane((L, 0, 0), (-1, 0, 0), material="glass"))
    sim.add_particles([[L / 4, 0, 0], [3 * L / 4, 0, 0]], r, "glass", vel=[[-v, 0, 0], [v, 0, 0]])
    e0 = sim.kinetic_energy()
    period = 2 * (L / 2 - 2 * r) / v
    n_periods = 334
    sim.run((n_periods + 0.25) * period)  # ends in free flight (between collisions)
    st = sim.state
    in_flight = (st.pos[0, 0] > r) and (st.pos[1, 0] - st.pos[0, 0] > 2 * r) and (st.pos[1, 0] < L - r)
    drift = abs(sim.kinetic_energy() - e0) / e0 if in_flight else float("nan")
    return [Case("energy_drift_1002_elastic_collisions", 0.0, drift, drift, 1e-3, bool(drift < 1e-3))]


def case_rolling_friction() -> list[Case]:
    """A steel sphere (r 5 mm) released on a steel incline with rolling friction mu_r = 0.1
    (constant directional torque) and mu_s = 0.8. Rigid-body theory of that torque law:
    it stays put while tan(theta) <= mu_r, and above rolls without slip at
    a = g (sin(theta) - mu_r cos(theta)) / (1 + I / (m a_c^2)), a_c = r - overlap."""
    steel = Material("steel", 7800, 7.992e10, 0.29)
    mu_r, r, g = 0.1, 5e-3, 9.81
    tab = _table("incline", [steel], {("steel", "steel"): (0.5, 0.8, mu_r)})
    m = 7800 * 4 / 3 * math.pi * r ** 3
    out = []
    for ratio in (0.8, 2.0):
        th = math.atan(ratio * mu_r)
        n = np.array([math.sin(th), 0.0, math.cos(th)])
        down = np.array([math.cos(th), 0.0, -math.sin(th)])
        d_eq = (m * g * math.cos(th) / (4 / 3 * _elastic_pair(steel, steel) * math.sqrt(r))) ** (2 / 3)
        sim = Simulation(tab, gravity=(0, 0, -g))
        sim.add_wall(Plane((0, 0, 0), tuple(n), material="steel"))
        sim.add_particles([n * (r - d_eq)], r, "steel")
        sim.run(0.01)  # let the contact settle
        v0, t0 = float(sim.state.vel[0] @ down), sim.time
        sim.run(0.1)
        acc = (float(sim.state.vel[0] @ down) - v0) / (sim.time - t0)
        if ratio < 1:
            scale = g * math.sin(th)
            out.append(Case(f"rolling_friction_holds_tan_theta_{ratio:g}mu_r_accel_over_g_sin", 0.0, acc / scale,
                            abs(acc / scale), 1e-3, bool(abs(acc / scale) < 1e-3)))
        else:
            arm = r - d_eq
            theory = g * (math.sin(th) - mu_r * math.cos(th)) / (1 + 0.4 * r * r / (arm * arm))
            out.append(_case(f"rolling_friction_incline_accel_tan_theta_{ratio:g}mu_r_m_s2", theory, acc, 0.01))
    return out


def heap_angle(mu_r: float, n: int = 1000, seed: int = 0) -> float:
    """Angle of repose (deg) of a heap poured on a rough floor: n beads (r 2 mm, radius sd
    3 %, mu_s 0.5, e 0.3, rolling friction mu_r) fed at 2000/s by a simcore.factory from a
    12 mm wide box 5-7 cm up. The angle is the slope of the heap's top surface (highest
    bead per 4 mm ring) between 20 % and 80 % of its radius (95th percentile of the beads'
    distances from the axis)."""
    from simcore.factory import Factory, Feed

    r = 2e-3
    bead, floor = Material("bead", 2500, 5e6, 0.3), Material("floor", 2500, 5e6, 0.3)
    tab = _table("heap", [bead, floor], {("bead", "bead"): (0.3, 0.5, mu_r), ("bead", "floor"): (0.3, 0.8, 0.3)})
    sim = Simulation(tab, seed=seed, sample_interval=0.005)
    sim.add_wall(Plane((0, 0, 0), (0, 0, 1), material="floor"))
    sim.add_species("bead", "bead")
    rate = 2000.0
    sim.add_factory(Factory((-3 * r, -3 * r, 0.05), (3 * r, 3 * r, 0.07),
                            (Feed("bead", rate, r, 0.03, velocity=(0, 0, -0.5)),),
                            stop=n / rate))
    sim.run(n / rate + 0.1)
    for _ in range(50):
        sim.run(0.02)
        if sim.kinetic_energy() / sim.state.n < 1e-10:
            break
    p = sim.state.pos[: sim.state.n]
    rho = np.hypot(p[:, 0] - np.median(p[:, 0]), p[:, 1] - np.median(p[:, 1]))
    big_r = np.percentile(rho, 95)
    edges = np.arange(0, big_r + 2 * r, 2 * r)
    ring = np.digitize(rho, edges)
    ring_centres, ring_tops = [], []
    for k in range(1, len(edges)):
        sel = ring == k
        if np.count_nonzero(sel) >= 3:
            ring_centres.append(0.5 * (edges[k - 1] + edges[k]))
            ring_tops.append(p[sel, 2].max())
    centres, tops = np.array(ring_centres), np.array(ring_tops)
    span = (centres > 0.2 * big_r) & (centres < 0.8 * big_r)
    return math.degrees(math.atan(-np.polyfit(centres[span], tops[span], 1)[0]))


def case_heap() -> list[Case]:
    """Poured heaps with mu_r = 0, 0.1 and 0.3 (mu_s 0.5). Expected, and asserted: rolling
    friction makes the heap steeper (Zhou et al. 2001, Phys. Rev. E 64:021301), and a heap
    with rolling friction stands at least at atan(mu_r), the slope one sphere holds on
    (case_rolling_friction). No published correlation for this exact set-up is encoded: the
    angles are reported for judgement (about 20-25 deg without rolling friction is the usual
    range for frictional spheres)."""
    angles = [heap_angle(m) for m in (0.0, 0.1, 0.3)]
    out = []
    for (m0, a0), (m1, a1) in zip(zip((0.0, 0.1), angles[:2]), zip((0.1, 0.3), angles[1:])):
        out.append(Case(f"heap_angle_deg_mu_r_{m1:g}_steeper_than_mu_r_{m0:g}", a0, a1,
                        max(0.0, (a0 - a1) / a0), 0.0, bool(a1 > a0)))
    for m, a in zip((0.1, 0.3), angles[1:]):
        lower = math.degrees(math.atan(m))
        out.append(Case(f"heap_angle_deg_mu_r_{m:g}_at_least_atan_mu_r", lower, a, max(0.0, (lower - a) / lower), 0.0,
                        bool(a >= lower)))
    return out


CASES = {fn.__name__.removeprefix("case_"): fn for fn in (
    case_hertz_wall, case_hertz_pair, case_restitution, case_oblique, case_rolling, case_rolling_friction,
    case_terminal_velocity, case_energy, case_heap)}
SLOW = ("heap",)  # left out of --quick: three poured heaps of 1000 beads


def cases(quick: bool = False, only=None) -> list[Case]:
    """Every case of this group (``only``: names of CASES); ``quick`` leaves out SLOW ones."""
    out = []
    for name, fn in CASES.items():
        if (only and name not in only) or (quick and not only and name in SLOW):
            continue
        out.extend(fn())
    return out
