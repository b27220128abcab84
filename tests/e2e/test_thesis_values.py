"""Every value of docs/method.md for the model and analysis stages, reproduced through the pipeline.

Tolerances follow the printed digits and docs/method.md "Conventions": the ch. 4 poles
agree with a recomputation only to ~1e-3 relative, zeros, P̃, Q̃ and ε to ~1e-4.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import analysis_of, design_of


def _rel(a, b):
    return abs(a - b) / abs(b)


class TestChapter4VanDeVusse:
    an = property(lambda self: analysis_of("ch4_vdv_nonisothermal"))
    se = property(lambda self: design_of("ch4_vdv_nonisothermal").seom)

    def test_poles_match_thesis(self):
        poles = sorted(self.an.linearization.poles, key=lambda z: (z.real, z.imag))
        thesis = [complex(-96.518, 0), complex(-33.141, -9.8118), complex(-33.141, 9.8118)]
        for p, t in zip(poles, thesis):
            assert abs(p - t) / abs(t) < 1e-3

    def test_zeros_match_thesis(self):
        zeros = sorted(z.real for z in self.an.linearization.zeros)
        assert _rel(zeros[0], -11.1673) < 1e-4
        assert _rel(zeros[1], 122.6824) < 1e-4
        assert all(abs(z.imag) < 1e-9 for z in self.an.linearization.zeros)
        assert self.an.minimum_phase is False

    def test_zero_polynomial(self):
        for c, t in zip(self.an.linearization.zero_polynomial, [-0.9, 100.3636, 1233.0296]):
            assert _rel(c, t) < 1e-4

    @pytest.mark.parametrize("j, thesis", [(0, [-654.7228, -173130.6147]),
                                           (1, [-535.3284, 33842.4452])])
    def test_psi_zero_polynomials(self, j, thesis):
        q = self.an.psi.zero_polynomials[j]
        assert _rel(q[0], thesis[0]) < 1e-4 and _rel(q[1], thesis[1]) < 1e-4
        assert q[2] == 0.0   # Q̃_j has no constant term (4.9)

    def test_epsilon_from_unshifted_zeros(self):
        eps = self.se.epsilon
        assert _rel(eps[0], -6.2415e-4) < 1e-4
        assert _rel(eps[1], -2.5991e-3) < 1e-4

    def test_desired_zeros_keep_lhp_and_mirror_rhp(self):
        z = sorted(z.real for z in self.se.desired_zeros)
        assert _rel(z[0], -122.6824) < 1e-4 and _rel(z[1], -11.1673) < 1e-4
        # z⁰ is a fact of the process (the analysis); the design took it (no seom.zeros)
        assert sorted(z.real for z in self.an.psi.default_zeros) == z
        # the assignment really places the zeros of h_e
        he = sorted(z.real for z in self.se.he_zeros)
        assert np.allclose(he, z, rtol=1e-8)

    def test_singular_time(self):
        se = self.se
        # L_g h(0) = -x2d = -0.9 (4.48); L_g h_e(0) = +0.9 (docs/method.md, Conventions)
        assert se.lgh == pytest.approx(-0.9, rel=1e-12)
        assert se.lghe == pytest.approx(0.9, rel=1e-4)
        assert se.singular_time == pytest.approx(math.log(2) / 0.3, rel=1e-4)
        # "the b̂_min margin is gone by ~1.4 h" (docs/method.md, Conventions)
        assert 1.2 < se.margin_lost_time < 1.5

    def test_matching_and_relative_degrees(self):
        assert self.an.relative_degree == 1
        assert self.an.w == 1          # Δg = e_g[1,1,1] reaches C_B at once
        assert self.an.kappa == 2      # Δf = [-e_f x1, 0, 0] reaches C_B through k1 C_A
        assert self.an.matching == "generalized"

    def test_printed_point_is_near_equilibrium(self):
        # docs/method.md: an equilibrium to ~1e-5 relative
        assert max(self.an.model.state_space.residual_relative) < 1e-5


class TestChapter3CSTR:
    an = property(lambda self: analysis_of("ch3_cstr"))

    def test_relative_degrees(self):
        assert (self.an.relative_degree, self.an.kappa, self.an.w) == (1, 1, 1)
        assert self.an.matching == "generalized"

    def test_zero_dynamics_3_41(self):
        # η̇ = −η(1 + Da exp(x2d/(1 + x2d/φ))), Da = 0.072, φ = 20, x2d = 0.886
        rate = 1 + 0.072 * math.exp(0.886 / (1 + 0.886 / 20))
        nf = self.an.normal_form
        assert [str(e) for e in nf.eta] == ["x1"]
        assert nf.zd_eigenvalues[0].real == pytest.approx(-rate, rel=1e-12)
        (q,) = nf.zero_dynamics
        (eta,) = nf.eta_symbols
        for v in (-0.3, 0.1, 0.7):
            assert float(q.subs(eta, v)) == pytest.approx(-rate * v, rel=1e-12)
        assert self.an.minimum_phase is True

    def test_b_min(self):
        # b̂_min = 1 − e_g/δ = 1 − 0.1/0.3 (3.43)
        assert self.an.b_min.value == pytest.approx(1 - 0.1 / 0.3, rel=1e-12)
        assert round(self.an.b_min.value, 4) == 0.6667


class TestChapter5CSTR:
    an = property(lambda self: analysis_of("ch5_cstr"))

    def test_steady_state(self):
        # u_d = 1: x1 = (1 + Da2 x2²)/(1 + Da1); (Da2 + Da3 − Da1 Da2/(1+Da1)) x2² + x2
        # − 1 − Da1/(1 + Da1) = 0 -> 1.125 x2² + x2 − 1.75 = 0; x3 = Da3 x2²
        x2 = (-1 + math.sqrt(1 + 4 * 1.125 * 1.75)) / (2 * 1.125)
        x3 = x2 ** 2
        x1 = (1 + 0.5 * x2 ** 2) / 4
        st = self.an.steady_state
        assert st["x1"] == pytest.approx(x1, rel=1e-10)
        assert st["x2"] == pytest.approx(x2, rel=1e-10)
        assert st["x3"] == pytest.approx(x3, rel=1e-10)
        # the printed values (0.3467, 0.8796, and x3d = 0.77369, docs/method.md Conventions)
        assert round(x1, 4) == 0.3467 and round(x2, 4) == 0.8796 and round(x3, 5) == 0.77369

    def test_zero_dynamics_minus_4(self):
        nf = self.an.normal_form
        assert self.an.relative_degree == 2
        assert nf.zd_eigenvalues[0].real == pytest.approx(-4.0, rel=1e-9)
        (q,) = nf.zero_dynamics
        (eta,) = nf.eta_symbols
        assert float(q.subs(eta, 0.5)) == pytest.approx(-2.0, rel=1e-9)   # (5.66)
        assert [str(e) for e in nf.eta] == ["x1"]                          # (5.60)

    def test_a_and_b_of_5_62_5_65(self):
        nf = self.an.normal_form
        ss = self.an.model.state_space
        x1, x2, x3 = ss.x
        pt = {x1: 0.05, x2: -0.1, x3: 0.02}
        x2d = 0.8796
        assert float(nf.a.subs(pt)) == pytest.approx(2 * (-0.1 + x2d), rel=1e-12)
        e_f = [s for s in nf.db.free_symbols if s.name == "e_f"][0]
        e_g = [s for s in nf.da.free_symbols if s.name == "e_g"][0]
        assert float(nf.db.subs({**pt, e_f: 0.05})) == pytest.approx(
            -2 * 0.05 * (-0.1) * (-0.1 + x2d), rel=1e-12)
        assert float(nf.da.subs({**pt, e_g: 0.3})) == pytest.approx(
            2 * 0.3 * (-0.1 + x2d), rel=1e-12)

    def test_b_min(self):
        assert self.an.b_min.value == pytest.approx(0.7, rel=1e-12)


def test_example_2_2_optimal_surface():
    c = analysis_of("ex2_2_sopdt").controller["sliding"]["c"]
    assert c[0] == pytest.approx(math.sqrt(0.03 * 2), rel=1e-12)
    assert round(c[0], 4) == 0.2449 and c[1] == 2.0


def test_example_2_3_optimal_surface():
    c = analysis_of("ex2_3_high_order").controller["sliding"]["c"]
    assert c[0] == pytest.approx(0.6, rel=1e-12) and c[1] == 1.2


def test_example_2_3_true_plant():
    tf = analysis_of("ex2_3_high_order").tf
    assert tf.gain == 1.0
    assert np.allclose([p.real for p in tf.poles], -1.0, atol=2e-3)   # 5-fold pole at -1


def test_example_2_4_equivalent_delay():
    eq = analysis_of("ex2_4_vdv_isothermal").design_model.equivalent
    assert eq["theta"] == pytest.approx(1.0956 + 1.2259 / 9.1785, rel=1e-12)
    assert round(eq["theta"], 4) == 1.2292
    assert eq["b1"] == 9.1785 and eq["a2"] == 10.6375 and eq["a1"] == 18.2149


def test_example_2_4_inverse_response():
    an = analysis_of("ex2_4_vdv_isothermal")
    assert an.minimum_phase is False   # "exhibits the undesirable inverse response"
    assert an.linearization.zeros[0].real > 0


def test_wood_berry_rga_and_decouplers():
    ma = analysis_of("ex2_5_wood_berry").matrix
    lam = 1 / (1 - 18.9 * 6.6 / (12.8 * 19.4))
    assert ma.rga[0, 0] == pytest.approx(lam, rel=1e-12)
    assert round(ma.rga[0, 0], 2) == 2.01 and round(ma.rga[0, 1], 2) == -1.01
    assert ma.pairing == (0, 1)
    assert ma.decouplers[1, 0] == pytest.approx(-6.6 / 19.4, rel=1e-12)    # D21 = -0.34
    assert ma.decouplers[0, 1] == pytest.approx(-18.9 / 12.8, rel=1e-12)   # D12 = -1.48
    assert round(ma.decouplers[1, 0], 2) == -0.34 and round(ma.decouplers[0, 1], 2) == -1.48
    KD = ma.gains @ ma.decouplers
    assert abs(KD[0, 1]) < 1e-12 and abs(KD[1, 0]) < 1e-12    # K D is diagonal


def test_example_2_1_fopdt_parameters():
    tf = analysis_of("ex2_1_fopdt").tf
    assert tf.parameters["a"] == 0.25 and tf.parameters["b"] == 0.25 and tf.theta == 8.0
