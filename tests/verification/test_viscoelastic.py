"""The Kelvin-Voigt viscoelastic wall: damping and dispersion, elastic limit, mass, order.

Wall law P = p0 + beta (sqrt(A) - sqrt(A0)) + (Gamma / (A0 sqrt(A))) dA/dt.

Linearised about rest (A = A0 + a, Q = q, no friction, no convection), with
c0^2 = beta sqrt(A0) / (2 rho) and C_v = Gamma / (rho sqrt(A0)):

    a_t + q_x = 0,    q_t + (A0/rho) p_x = 0,    p = (rho c0^2 / A0) a + (Gamma / A0^1.5) a_t

For a wave exp(i (omega t - k x)) this gives omega^2 = k^2 (c0^2 + i omega C_v), so

    k = omega / sqrt(c0^2 + i omega C_v) = k_r - i k_i,

phase speed omega / k_r and attenuation 2 pi k_i / k_r nepers per wavelength.  The
relation is derived here again with numpy, not taken from the package.

The run: a long uniform vessel driven by Q(t) = Q0 sin(omega t) (u/c ~ 2e-4, linear),
measured by least-squares fits of the complex amplitude of Q at two probes 0.4 wavelengths
apart over the last two periods, before any reflection from the outlet can return.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from hemo_fmu import Simulation
from hemo_fmu.model import Junction, Probe, Vessel, Waveform

from .conftest import (DISTAL, PROXIMAL, Port, cell_average_restrict, constant, load,
                       reflective_port, single_vessel_model)

RHO = 1060.0
A0 = 1.0e-4  # m^2
C0 = 5.0  # m/s
BETA = 2.0 * RHO * C0 ** 2 / math.sqrt(A0)  # Pa/m, so that c0 = 5 m/s exactly
CV = 0.5  # m^2/s: omega C_v / c0^2 = 0.13 .. 0.5 over the frequencies below
GAMMA = CV * RHO * math.sqrt(A0)  # Pa s m
Q0 = 1.0e-7  # m^3/s
LENGTH, CELL = 14.0, 5.0e-3  # m
X1 = 1.0  # m, first probe
TOL = 0.02


def kelvin_voigt_wavenumber(omega, c0, cv):
    """Complex k of the linearised Kelvin-Voigt tube (module doc), decaying in +x."""
    return omega / np.sqrt(c0 ** 2 + 1j * omega * cv)


def _complex_amplitude(t, q, omega):
    """Z with q ~ Re(Z exp(i omega t)) + const, least squares."""
    M = np.column_stack([np.cos(omega * t), np.sin(omega * t), np.ones_like(t)])
    (a, b, _), *_ = np.linalg.lstsq(M, q, rcond=None)
    return a - 1j * b


def _sine_inflow(freq):
    t = np.linspace(0.0, 1.0 / freq, 2001)
    return Waveform("table", times=t, values=Q0 * np.sin(2.0 * math.pi * freq * t),
                    period=1.0 / freq)


def _with_gamma(model, gamma):
    for v in model.vessels:
        v.Gamma = constant(gamma)
    return model


@pytest.mark.parametrize("freq", [1.0, 2.0, 4.0])
def test_damping_and_dispersion_follow_kelvin_voigt(freq):
    omega = 2.0 * math.pi * freq
    k = kelvin_voigt_wavenumber(omega, C0, CV)
    wavelength = 2.0 * math.pi / k.real
    x2 = X1 + 0.4 * wavelength
    t_end = x2 / C0 + 3.0 / freq + 0.2
    # no reflection from the outlet reaches the far probe before t_end
    assert (2.0 * LENGTH - x2) / (1.1 * C0) > t_end + 0.3
    inlet = Port(name="in", vessel="v", end=PROXIMAL, kind="flow", waveform=_sine_inflow(freq))
    model = single_vessel_model(inlet, reflective_port("out", "v", DISTAL, 0.0), length=LENGTH,
                                n_cells=int(round(LENGTH / CELL)), A0=A0, beta=BETA, rho=RHO,
                                mu=0.0, probes=[Probe("p1", "v", X1), Probe("p2", "v", x2)],
                                end_time=t_end, output_dt=1.0 / (200.0 * freq))
    _with_gamma(model, GAMMA)
    res = Simulation(model).run()
    window = res.times >= t_end - 2.0 / freq
    t = res.times[window]
    z1 = _complex_amplitude(t, res.probe("p1", "Q")[window], omega)
    z2 = _complex_amplitude(t, res.probe("p2", "Q")[window], omega)
    k_num = 1j * np.log(z2 / z1) / (x2 - X1)
    speed, speed_num = omega / k.real, omega / k_num.real
    att, att_num = 2.0 * math.pi * -k.imag / k.real, 2.0 * math.pi * -k_num.imag / k_num.real
    msg = (f"f = {freq} Hz: phase speed {speed_num:.4f} vs {speed:.4f} m/s "
           f"({speed_num / speed - 1:+.2%}); attenuation {att_num:.4f} vs {att:.4f} Np/wavelength "
           f"({att_num / att - 1:+.2%})")
    print(msg)
    # the wall matters here: the elastic tube would give c0 and no attenuation
    assert att > 0.3 and speed > 1.005 * C0
    assert abs(speed_num / speed - 1.0) <= TOL, msg
    assert abs(att_num / att - 1.0) <= TOL, msg


def _single_vessel_samples(gamma):
    model = load("single_vessel")
    model.run.end_time = 0.6
    if gamma is not None:
        _with_gamma(model, gamma)
    return Simulation(model).run().samples


def test_zero_gamma_is_the_elastic_wall_bit_for_bit():
    elastic = _single_vessel_samples(None)
    assert np.array_equal(elastic, _single_vessel_samples(0.0))


def test_vanishing_gamma_converges_to_the_elastic_wall():
    elastic = _single_vessel_samples(None)
    peak = np.max(np.abs(elastic[:, :, 0]))
    d_tiny = np.max(np.abs(_single_vessel_samples(1e-9)[:, :, 0] - elastic[:, :, 0]))
    d_small = np.max(np.abs(_single_vessel_samples(1e-6)[:, :, 0] - elastic[:, :, 0]))
    # round-off-sized at Gamma = 1e-9 Pa s m, and the change is about linear in Gamma
    # (not exactly: the minmod limiter is not differentiable)
    assert d_tiny <= 1e-8 * peak, (d_tiny, peak)
    assert d_small > 0.0 and 0.5e-3 <= d_tiny / d_small <= 2e-3, (d_tiny, d_small)


@pytest.mark.parametrize("name", ["single_vessel", "aortic_bifurcation"])
def test_viscoelastic_wall_conserves_mass(name):
    model = _with_gamma(load(name), 2.0)
    sim = Simulation(model)
    V0 = sim.vessel_volume()
    worst, throughput = 0.0, 0.0
    t_end = 0.8
    for t in np.linspace(0.0, t_end, 9)[1:]:
        sim.advance(t)
        net_in = sum(sim.port_volume(p.name) * (1.0 if p.end == PROXIMAL else -1.0)
                     for p in model.ports)
        inlet = max(abs(sim.port_volume(p.name)) for p in model.ports if p.kind == "flow")
        throughput = max(throughput, inlet)
        worst = max(worst, abs(sim.vessel_volume() - V0 - net_in))
    assert throughput > 0.0
    assert worst <= 1e-10 * throughput, (worst, throughput)


# smooth pulse of tests/verification/test_convergence.py, here with a viscoelastic wall
CONV_A0, CONV_BETA, CONV_L, CONV_T_EVAL = 3.22e-4, 1.87e6, 0.75, 0.15
CONV_GAMMA = 1.0  # Pa s m: C_v = 0.053 m^2/s, omega C_v / c0^2 ~ 0.2 for the 0.1 s pulse


def _conv_area(n_cells):
    t = np.linspace(0.0, 0.1, 20001)
    q = 2.0e-5 * np.sin(math.pi * t / 0.1) ** 2
    wf = Waveform("table", times=np.append(t, 100.0), values=np.append(q, 0.0), period=0.0)
    inlet = Port(name="in", vessel="v", end=PROXIMAL, kind="flow", waveform=wf)
    model = single_vessel_model(inlet, reflective_port("out", "v", DISTAL, 0.0), length=CONV_L,
                                n_cells=n_cells, A0=CONV_A0, beta=CONV_BETA, rho=RHO, mu=0.0,
                                end_time=CONV_T_EVAL)
    _with_gamma(model, CONV_GAMMA)
    sim = Simulation(model)
    sim.advance(CONV_T_EVAL)
    return sim.A.copy()


def test_grid_order_with_viscoelastic_wall():
    grids = [300, 600, 1200, 2400]
    areas = [_conv_area(n) for n in grids]
    errors = [float(np.sum(np.abs(areas[k] - cell_average_restrict(areas[k + 1], 2)))
                    * CONV_L / grids[k]) for k in range(len(grids) - 1)]
    orders = [math.log2(errors[k] / errors[k + 1]) for k in range(len(errors) - 1)]
    msg = f"L1 self-differences {errors}, observed orders {orders}"
    print(msg)
    assert (areas[-1].max() - CONV_A0) / CONV_A0 > 0.005, "the pulse is not in the vessel"
    assert min(orders) >= 1.8, msg


def _transfer(p, dt, dz, c0, cv, friction):
    """The signal p(t) carried dz downstream by the linearised tube with friction
    K = K_R / A0: k^2 = omega (omega - i K) / (c0^2 + i omega C_v) (module doc plus the
    friction term -K q of the momentum equation), the root that decays downstream."""
    n = 4 * len(p)  # zero padding: the pulse and its tail do not wrap around
    omega = 2.0 * math.pi * np.fft.rfftfreq(n, dt)
    omega[0] = 1e-12
    k = np.sqrt(omega * (omega - 1j * friction) / (c0 ** 2 + 1j * omega * cv))
    k = np.where(k.real < 0.0, -k, k)
    return np.fft.irfft(np.fft.rfft(p, n) * np.exp(-1j * k * dz), n)[:len(p)]


def test_bundled_single_vessel_visco_pulse_follows_the_linear_relation():
    """The half-sine pulse of single_vessel_visco.toml, recorded at z = 50 cm and carried to
    100 and 150 cm by the linearised Kelvin-Voigt relation, matches the run there (L2 over
    the first second, before the outlet's small reflection returns) within 2 %; the elastic
    relation misses by several per cent, so the check sees the wall."""
    model = load("single_vessel_visco")
    c = model.vessels[0]
    A0_, beta_, gamma_ = (float(f(np.array([0.0]))[0]) for f in (c.A0_at, c.beta_at, c.Gamma_at))
    rho, mu = model.blood.rho, model.blood.mu
    c0 = math.sqrt(beta_ * math.sqrt(A0_) / (2.0 * rho))
    cv = gamma_ / (rho * math.sqrt(A0_))
    friction = 2.0 * math.pi * (c.gamma + 2.0) * mu / rho / A0_
    res = Simulation(model).run()
    t = res.times
    window = t < 1.0
    p50 = res.probe("z50")
    for name, dz in (("z100", 0.5), ("z150", 1.0)):
        p = res.probe(name)
        visco = _transfer(p50, t[1] - t[0], dz, c0, cv, friction)
        elastic = _transfer(p50, t[1] - t[0], dz, c0, 0.0, friction)
        err = np.linalg.norm((visco - p)[window]) / np.linalg.norm(p[window])
        err_el = np.linalg.norm((elastic - p)[window]) / np.linalg.norm(p[window])
        print(f"{name}: L2 error {err:.2%} (Kelvin-Voigt), {err_el:.2%} (elastic relation); "
              f"peak {p.max():.4f} Pa vs {visco.max():.4f} Pa")
        assert err <= TOL, (name, err)
        assert err_el > 2.0 * TOL, (name, err_el)
        assert abs(visco.max() / p.max() - 1.0) <= TOL


def test_a_junction_inside_a_viscoelastic_vessel_is_nearly_invisible():
    """single_vessel_visco cut in two at 1.25 m and rejoined by a junction: the viscous term
    holds each side's end flow at the junction's solution (Dirichlet), and the result stays
    within 1 % of what the wall itself changes (the measured 0.2 %)."""
    whole = Simulation(load("single_vessel_visco")).run()
    elastic = Simulation(load("single_vessel")).run()
    model = load("single_vessel_visco")
    v = model.vessels[0]
    model.vessels = [Vessel(name, 1.25, v.n_cells // 2, v.A0, v.beta, v.gamma, v.p0, v.Gamma)
                     for name in ("a", "b")]
    model.ports[0].vessel, model.ports[1].vessel = "a", "b"
    model.junctions = [Junction("j", [("a", DISTAL), ("b", PROXIMAL)])]
    model.probes = [Probe("z100", "a", 1.0), Probe("z150", "b", 0.25), Probe("z250", "b", 1.25)]
    cut = Simulation(model).run()
    for name in ("z100", "z150", "z250"):
        d = np.max(np.abs(cut.probe(name) - whole.probe(name)))
        wall = np.max(np.abs(elastic.probe(name) - whole.probe(name)))
        assert d <= 0.01 * wall, (name, d, wall)
