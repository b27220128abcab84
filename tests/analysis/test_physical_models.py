"""The shipped models in physical units (issue 11, item 8; docs/models.md) against numbers
computed here independently of smcgen.

For each of ``cstr_unstable``, ``chemostat_nmp`` and ``tanks_rd3`` the test writes the
balances again as plain Python (the parameters typed in from the model's sources, not read
through smcgen), and checks, against ``smcgen.analyze`` and ``smcgen analyze --json``:

- the operating point of the file is an equilibrium of these balances (residuals), and the
  steady state a root finder (SciPy) finds from it;
- the poles: eigenvalues of a central finite-difference Jacobian;
- the zeros: roots of the numerator of C adj(sI − A) B (``scipy.signal.ss2tf``), and the
  closed forms derived by hand (docs/models.md);
- the relative degree from the Markov parameters C A^k B and by hand, minimum phase;
- that the ``uncertainty`` section is exactly the physical change of the uncertain
  parameters: the plant of the parameter-error scenario equals these balances with the
  changed parameters.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml
from conftest import MODELS, analysis_of, same_roots
from scipy.optimize import fsolve
from scipy.signal import ss2tf

import smcgen.pipeline
from smcgen.cli import main
from smcgen.scenario.plant import plant_for_scenario

# --- exothermic CSTR (Seborg, Edgar & Mellichamp), time in min ---------------------------

CSTR = dict(q=100.0, V=100.0, CAf=1.0, Tf=350.0, rho=1000.0, Cp=0.239, dH=-5.0e4,
            ER=8750.0, k0=7.2e10, UA=5.0e4)
TC_OP = 300.0


def cstr_rhs(x, tc, p=CSTR):
    ca, t = x
    k = p["k0"] * math.exp(-p["ER"] / t)
    return np.array([
        p["q"] / p["V"] * (p["CAf"] - ca) - k * ca,
        p["q"] / p["V"] * (p["Tf"] - t) + (-p["dH"]) / (p["rho"] * p["Cp"]) * k * ca
        + p["UA"] / (p["V"] * p["rho"] * p["Cp"]) * (tc - t)])


# --- chemostat, Monod growth + Pirt maintenance, time in h --------------------------------

CHEMO = dict(mu_max=0.6, Ks=0.5, Y=0.5, m=0.03, Sf=10.0)
D_OP = 0.1


def chemo_rhs(x, d, p=CHEMO):
    bx, s = x
    mu = p["mu_max"] * s / (p["Ks"] + s)
    return np.array([(mu - d) * bx, d * (p["Sf"] - s) - (mu / p["Y"] + p["m"]) * bx])


def chemo_steady(d, p=CHEMO):
    s = p["Ks"] * d / (p["mu_max"] - d)               # mu(S) = D
    return np.array([(p["Sf"] - s) * d / (d / p["Y"] + p["m"]), s])


# --- three Torricelli tanks in series (Johansson 2000 sizes), time in s -------------------

TANKS = dict(g=981.0, A=(28.0, 32.0, 28.0), a=(0.071, 0.057, 0.071))
Q_OP = 8.0


def tanks_rhs(x, qin, p=TANKS):
    out = [ai * math.sqrt(2 * p["g"] * hi) for ai, hi in zip(p["a"], x)]
    inflow = [qin, out[0], out[1]]
    return np.array([(inflow[i] - out[i]) / p["A"][i] for i in range(3)])


def tanks_steady(qin, p=TANKS):
    return np.array([(qin / ai) ** 2 / (2 * p["g"]) for ai in p["a"]])


# --- helpers ------------------------------------------------------------------------------

def fd_jacobian(fun, x0, u0, rel=1e-6):
    """Central differences of fun(x, u) in x and in u at (x0, u0)."""
    x0 = np.asarray(x0, float)
    n = len(x0)
    A = np.zeros((n, n))
    for j in range(n):
        h = rel * max(1.0, abs(x0[j]))
        e = np.zeros(n)
        e[j] = h
        A[:, j] = (fun(x0 + e, u0) - fun(x0 - e, u0)) / (2 * h)
    hu = rel * max(1.0, abs(u0))
    B = (fun(x0, u0 + hu) - fun(x0, u0 - hu)) / (2 * hu)
    return A, B


def tf_zeros(A, B, C):
    """Roots of the numerator of C adj(sI − A) B (coefficients below 1e-8 of the largest
    are finite-difference noise)."""
    num, _ = ss2tf(A, B.reshape(-1, 1), C.reshape(1, -1), np.zeros((1, 1)))
    num = np.trim_zeros(np.where(np.abs(num[0]) < 1e-8 * np.abs(num[0]).max(), 0, num[0]),
                        "f")
    return np.roots(num)


def relative_degree(A, B, C):
    """First k with C A^(k-1) B != 0 (Markov parameters, relative to their scale)."""
    n = len(A)
    markov = [float(C @ np.linalg.matrix_power(A, k) @ B) for k in range(n)]
    scale = max(abs(v) for v in markov)
    return next(k + 1 for k, v in enumerate(markov) if abs(v) > 1e-9 * scale)




def analyze_json(name, capsys) -> dict:
    code = main(["analyze", str(MODELS / f"{name}.yaml"), "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    return json.loads(out)


def cplx(pairs):
    return [complex(re, im) for re, im in pairs]


def printed(v: float) -> str:
    """A number as the text report prints it (6 significant digits)."""
    return f"{v:.6g}"


# --- CSTR ---------------------------------------------------------------------------------

def cstr_point():
    doc = yaml.safe_load((MODELS / "cstr_unstable.yaml").read_text())
    return np.array([doc["states"]["CA"], doc["states"]["T"]]), doc["input"]["Tc"]


def test_cstr_operating_point_is_the_middle_steady_state():
    x0, tc = cstr_point()
    assert tc == TC_OP
    r = cstr_rhs(x0, tc)
    # relative to the largest term of each balance (q/V*Tf = 350 K/min; q/V*CAf = 1)
    assert abs(r[0]) < 1e-9 and abs(r[1]) / 350.0 < 1e-9
    # the three steady states at T_c = 300 K; the file's is the middle one
    temps = []
    for guess in (320.0, 350.0, 370.0):
        sol = fsolve(lambda v: cstr_rhs(v, tc), [0.5, guess], xtol=1e-13)
        temps.append(sol[1])
    assert temps[0] == pytest.approx(324.4754, abs=1e-3)
    assert temps[1] == pytest.approx(x0[1], abs=1e-6)
    assert temps[2] == pytest.approx(369.7049, abs=1e-3)


def test_cstr_poles_zero_and_relative_degree(capsys):
    x0, tc = cstr_point()
    A, B = fd_jacobian(cstr_rhs, x0, tc)
    C = np.array([0.0, 1.0])
    poles = np.linalg.eigvals(A)
    assert np.sort(poles.real) == pytest.approx([-0.454227, 2.83444], abs=5e-6)   # printed digits
    zeros = tf_zeros(A, B, C)
    # by hand: with T held, dC_A/dt = -(q/V + k(T_op)) C_A: the zero is -(q/V + k(T_op))
    k_op = CSTR["k0"] * math.exp(-CSTR["ER"] / x0[1])
    assert zeros == pytest.approx([-(1.0 + k_op)], rel=1e-6)
    assert zeros[0] == pytest.approx(-2.00033, abs=1e-5)
    # T_c enters dT/dt directly: C B = UA/(V rho Cp) != 0
    assert relative_degree(A, B, C) == 1
    assert float(C @ B) == pytest.approx(CSTR["UA"] / (CSTR["V"] * CSTR["rho"] * CSTR["Cp"]))

    an = analysis_of("cstr_unstable")
    assert an.relative_degree == 1 and an.minimum_phase is True
    assert same_roots(an.linearization.poles, poles, rtol=1e-6)
    assert same_roots(an.linearization.zeros, zeros, rtol=1e-6)
    assert printed(max(p.real for p in an.linearization.poles)) == "2.83444"
    # b_min = 1 - sup|Δg/g| = 1 - 0.2 (UA +-20 %)
    assert an.b_min.value == pytest.approx(0.8, abs=1e-12)

    obj = analyze_json("cstr_unstable", capsys)
    assert obj["relative_degree"] == 1 and obj["minimum_phase"] is True
    assert same_roots(cplx(obj["linearization"]["poles"]), poles, rtol=1e-6)
    assert same_roots(cplx(obj["linearization"]["zeros"]), zeros, rtol=1e-6)
    assert obj["steady_state"]["T"] == pytest.approx(x0[1], abs=1e-6)
    assert obj["delay"] == 0.1 and obj["input_limits"] == [-30.0, 30.0]
    assert all(abs(v) < 1e-6 for v in obj["equilibrium_residuals"].values())


# --- chemostat ----------------------------------------------------------------------------

def test_chemostat_operating_point_is_the_steady_state():
    x0 = chemo_steady(D_OP)
    assert x0 == pytest.approx([99 / 23, 0.1], rel=1e-15)
    assert np.abs(chemo_rhs(x0, D_OP)).max() < 1e-14
    op = analysis_of("chemostat_nmp").model.state_space.operating_point
    assert [op["X"], op["S"]] == pytest.approx(list(x0), rel=1e-14)
    # the highest steady biomass over D: the operating point is on the rising branch,
    # 0.245 g/L below it (docs/models.md)
    ds = np.linspace(0.05, 0.5, 45001)
    xs = np.array([chemo_steady(d)[0] for d in ds])
    assert ds[xs.argmax()] == pytest.approx(0.2417, abs=1e-3)
    assert xs.max() == pytest.approx(4.5490, abs=1e-4)


def test_chemostat_output_is_non_minimum_phase(capsys):
    x0 = chemo_steady(D_OP)
    A, B = fd_jacobian(chemo_rhs, x0, D_OP)
    C = np.array([1.0, 0.0])
    poles = np.linalg.eigvals(A)
    assert np.sort(poles.real) == pytest.approx([-7.15867, -0.115245], abs=1e-5)
    zeros = tf_zeros(A, B, C)
    # by hand (docs/models.md): z = -D + mu'(S) X m / D
    p = CHEMO
    mu_prime = p["mu_max"] * p["Ks"] / (p["Ks"] + x0[1]) ** 2
    z_hand = -D_OP + mu_prime * x0[0] * p["m"] / D_OP
    assert zeros == pytest.approx([z_hand], rel=1e-6)
    assert z_hand == pytest.approx(449 / 460, rel=1e-12)   # 0.976087...
    assert relative_degree(A, B, C) == 1                   # C B = -X != 0
    # without maintenance the zero is -D whatever mu(S) (docs/models.md, decision 74)
    p0 = {**CHEMO, "m": 0.0}
    x00 = chemo_steady(D_OP, p0)
    A0, B0 = fd_jacobian(lambda x, u: chemo_rhs(x, u, p0), x00, D_OP)
    assert tf_zeros(A0, B0, C) == pytest.approx([-D_OP], rel=1e-6)

    an = analysis_of("chemostat_nmp")
    assert an.relative_degree == 1 and an.minimum_phase is False
    assert same_roots(an.linearization.poles, poles, rtol=1e-6)
    assert same_roots(an.linearization.zeros, zeros, rtol=1e-6)
    assert printed(an.linearization.zeros[0].real) == "0.976087"
    se = smcgen.pipeline.design(an).seom
    assert se is not None and se.redesign.passed

    obj = analyze_json("chemostat_nmp", capsys)
    assert obj["minimum_phase"] is False and obj["recommended_scheme"] in ("seom_smc",
                                                                            "nmp_smc")
    assert same_roots(cplx(obj["linearization"]["zeros"]), zeros, rtol=1e-6)
    assert same_roots(cplx(obj["linearization"]["poles"]), poles, rtol=1e-6)
    # the SEOM mirrors the zero: its h_e has the zero -0.1628 and L_g h_e(0) = -L_g h(0) = X
    assert cplx(obj["seom"]["desired_zeros"]) == pytest.approx([-z_hand], rel=1e-9)
    assert obj["seom"]["Lg_h"] == pytest.approx(-x0[0], rel=1e-12)
    assert obj["seom"]["Lg_he"] == pytest.approx(x0[0], rel=1e-9)


# --- three tanks --------------------------------------------------------------------------

def test_tanks_operating_point_is_the_steady_state():
    x0 = tanks_steady(Q_OP)
    assert np.abs(tanks_rhs(x0, Q_OP)).max() < 1e-15
    op = analysis_of("tanks_rd3").model.state_space.operating_point
    assert [op["h1"], op["h2"], op["h3"]] == pytest.approx(list(x0), rel=1e-14)
    assert x0 == pytest.approx([6.47089, 10.0399, 6.47089], abs=1e-4)


def test_tanks_relative_degree_three_no_zeros(capsys):
    x0 = tanks_steady(Q_OP)
    A, B = fd_jacobian(tanks_rhs, x0, Q_OP)
    C = np.array([0.0, 0.0, 1.0])
    poles = np.linalg.eigvals(A)
    # A is lower bidiagonal: poles -q/(2 A_i h_i) = -1/T_i
    by_hand = [-Q_OP / (2 * Ai * hi) for Ai, hi in zip(TANKS["A"], x0)]
    assert np.sort(poles.real) == pytest.approx(np.sort(by_hand), rel=1e-6)
    assert np.sort(by_hand) == pytest.approx([-0.0220769, -0.0220769, -0.0124503], abs=1e-7)
    # C B = C A B = 0, C A^2 B != 0: the input reaches h3 through h1 and h2
    assert relative_degree(A, B, C) == 3
    assert tf_zeros(A, B, C).size == 0
    # the gain chain by hand: C A^2 B = (1/A1)(q1'/A2)(q2'/A3), q_i' = a_i sqrt(g/(2 h_i))
    markov3 = float(C @ A @ A @ B)
    dq = [ai * math.sqrt(TANKS["g"] / (2 * hi)) for ai, hi in zip(TANKS["a"], x0)]
    assert markov3 == pytest.approx(dq[0] * dq[1] / (TANKS["A"][0] * TANKS["A"][1]
                                                     * TANKS["A"][2]), rel=1e-6)

    an = analysis_of("tanks_rd3")
    assert an.relative_degree == 3 and an.minimum_phase is True
    assert same_roots(an.linearization.poles, poles, rtol=1e-6)
    assert list(an.linearization.zeros) == []

    obj = analyze_json("tanks_rd3", capsys)
    assert obj["relative_degree"] == 3 and obj["minimum_phase"] is True
    assert obj["linearization"]["zeros"] == []
    assert same_roots(cplx(obj["linearization"]["poles"]), poles, rtol=1e-6)


# --- the uncertainty sections are the physical parameter changes ---------------------------

@pytest.mark.parametrize("name, scenario, rhs, point, u_op, changed", [
    ("cstr_unstable", "fouling_and_kinetics", cstr_rhs, lambda: cstr_point()[0], TC_OP,
     {**CSTR, "UA": 0.9 * CSTR["UA"], "k0": 1.05 * CSTR["k0"]}),
    ("chemostat_nmp", "growth_rate_error", chemo_rhs, lambda: chemo_steady(D_OP), D_OP,
     {**CHEMO, "mu_max": 0.9 * CHEMO["mu_max"]}),
    ("tanks_rd3", "outlet_errors", tanks_rhs, lambda: tanks_steady(Q_OP), Q_OP,
     {**TANKS, "a": (1.1 * 0.071, 0.9 * 0.057, 1.1 * 0.071)}),
])
def test_parameter_error_scenario_is_the_physical_change(name, scenario, rhs,
                                                         point, u_op, changed):
    model = analysis_of(name).model
    plant = plant_for_scenario(model, model.scenarios[scenario])
    x0 = np.asarray(point(), float)
    rng = np.random.default_rng(3)
    residual = rhs(x0, u_op)                  # the plant is shifted by the nominal residual
    for _ in range(5):
        dx = rng.uniform(-0.05, 0.05, len(x0)) * np.abs(x0)
        du = rng.uniform(-0.2, 0.2) * abs(u_op)
        want = rhs(x0 + dx, u_op + du, changed) - residual
        got = plant.rhs(list(dx), du)
        assert got == pytest.approx(want, rel=1e-9, abs=1e-12 * np.abs(want).max())
