import numpy as np
import pytest

from monitor.errors import ModelError, ParamsError
from monitor.physics.model import MAX_PP_M, ScreenModel, ellipse_slope, group_positions
from monitor.physics.params import ScreenParams, load_params


def test_stiffness_is_symmetric_positive_definite(model):
    for h in ({}, {"B": 0.2}, {"C": 0.65}):
        k = model.stiffness_matrix(h)
        assert np.allclose(k, k.T)
        assert np.all(np.linalg.eigvalsh(k) > 0)


def test_stiffness_diagonal_matches_paper_formulas(model):
    """K11, K22, K66 of the paper (with its K11 typo corrected) from the geometry."""
    p = model.params
    k = model.stiffness_matrix()
    assert k[0, 0] == pytest.approx(4 * p.k_x_n_m)
    assert k[1, 1] == pytest.approx(4 * p.k_y_n_m)
    assert k[5, 5] == pytest.approx(4 * (p.k_x_n_m * p.d_y_m**2 + p.k_y_n_m * p.d_x_m**2))
    assert k[3, 3] == pytest.approx(4 * (p.k_y_n_m * p.d_z_m**2 + p.k_z_n_m * p.d_y_m**2))


def test_groups_follow_the_label_convention(model):
    r = group_positions(model.params)
    assert list(np.sign(r[:, 0])) == [1, 1, -1, -1]  # A, B feed end (+X)
    assert list(np.sign(r[:, 2])) == [1, -1, -1, 1]
    assert np.all(r[:, 1] < 0)


def test_healthy_screen_has_no_rocking(model):
    y = model.harmonic()
    assert np.all(np.abs(y[2:5]) < 1e-15)


def test_symmetric_groups_give_the_same_peak_to_peaks(model):
    a, b = model.harmonic({"A": 0.5}), model.harmonic({"B": 0.5})
    assert np.allclose(np.abs(a), np.abs(b), rtol=1e-10)
    assert not np.allclose(a, b)  # but not the same motion: the phases differ


def test_delta_is_calibrated_to_theta_z_pp(model):
    assert 2 * abs(model.harmonic()[5]) == pytest.approx(np.radians(1.542e-2), rel=1e-9)
    assert 0.13 < model.delta_m < 0.145  # NOTES.md: about 0.137 m


def test_batched_harmonic_equals_single(model):
    hs = np.array([[1, 0.5, 1, 1], [1, 1, 0.7, 1]])
    batch = model.harmonic(hs)
    assert np.allclose(batch[0], model.harmonic({"B": 0.5}))
    assert np.allclose(batch[1], model.harmonic({"C": 0.7}))


def test_natural_frequencies_are_far_below_the_drive(model):
    f, phi = model.modes()
    assert f.max() < model.params.drive_hz / 3
    m = model.mass_matrix()
    assert np.allclose(phi.T @ m @ phi, np.eye(6), atol=1e-9)


def test_frequency_response_peaks_near_a_natural_frequency(model):
    w = np.linspace(2, 40, 400)
    resp = np.abs(model.frequency_response(w)[:, 1])
    f_peak = w[np.argmax(resp)] / (2 * np.pi)
    f, _ = model.modes()
    assert np.min(np.abs(f - f_peak)) < 0.1


def test_mass_lowers_the_response(model):
    assert abs(model.harmonic(mass_factor=1.15)[0]) < abs(model.harmonic(mass_factor=0.85)[0])


@pytest.mark.parametrize("bad", [{"E": 0.5}, {"A": 0.0}, {"A": 1.5}])
def test_bad_health_is_refused(model, bad):
    with pytest.raises(ModelError):
        model.harmonic(bad)


def test_ellipse_slope_sign_is_the_covariance_sign():
    assert ellipse_slope(1.0, 0.1) > 0
    assert ellipse_slope(1.0, -0.1) < 0
    assert np.sign(ellipse_slope(0.1, 1.0)) == np.sign(ellipse_slope(1.0, 0.1))


def test_screen_file_overrides_table_1(tmp_path):
    f = tmp_path / "big.toml"
    f.write_text("[screen]\nm_box_kg = 20000.0\nk_y_n_m = 1.2e6\n")
    p = load_params(f)
    assert p.m_box_kg == 20000.0 and p.k_y_n_m == 1.2e6 and p.k_x_n_m == ScreenParams().k_x_n_m
    assert abs(ScreenModel(p).harmonic()[0]) < abs(ScreenModel().harmonic()[0])


def test_screen_file_errors_are_clear(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("[screen]\nmass = 3\n")
    with pytest.raises(ParamsError, match="unknown screen parameter"):
        load_params(f)
    f.write_text("[screen]\nm_box_kg = -1\n")
    with pytest.raises(ParamsError, match="m_box_kg"):
        load_params(f)
    for line, named in [("rayleigh_b = -0.5", "rayleigh_b must be >= 0"), ("rayleigh_a = -5", "rayleigh_a"),
                        ("delta_m = -100", "delta_m .* within")]:  # the motion would grow without bound
        f.write_text(f"[screen]\n{line}\n")
        with pytest.raises(ParamsError, match=f"screen file {f}: {named}"):
            load_params(f)
    assert ScreenParams(rayleigh_a=0.0, rayleigh_b=0.0, delta_m=-0.1).delta_m == -0.1  # undamped, either side


@pytest.mark.parametrize("over", [{"omega_rad_s": 970.0}, {"omega_rad_s": 1e-6}, {"k_y_n_m": 1e300},
                                  {"theta_z_pp_deg": 1e-300}])
def test_parameters_no_exciter_offset_can_match_are_one_error_naming_them(over):
    """Speed typed in rpm (970 for the paper's 101.578 rad/s), or a stiffness or θz_pp no offset δ reaches."""
    from dataclasses import replace
    with pytest.raises(ModelError, match="no exciter offset delta_m") as e:
        ScreenModel(replace(ScreenParams(), **over))
    assert "\n" not in str(e.value) and "omega_rad_s" in str(e.value)


@pytest.mark.parametrize("over, named", [({"force_n": 1e300}, "no exciter offset"),
                                         ({"force_n": 1e300, "delta_m": 0.1}, "7.57e\\+291 m and .* rad peak-to-peak"),
                                         ({"force_n": 2e7, "delta_m": 0.1}, "0.151 m and .* rad peak-to-peak"),
                                         ({"delta_m": 1.0, "j_z_kgm2": 1e-9, "k_x_n_m": 1e-3, "k_y_n_m": 1e-3,
                                           "k_z_n_m": 1e-3}, "m and 1.3.e\\+07 rad peak-to-peak")])
def test_a_force_no_screen_could_take_is_refused_quietly_naming_the_file(tmp_path, over, named):
    """Before, 1e300 N overflowed inside numpy (RuntimeWarnings on the terminal), and with delta_m given the
    simulator wrote blocks every monitor refuses (bad_value); a tenfold force (0.04 m) still simulates."""
    import warnings

    from monitor.apps.cli import main
    from monitor.errors import ConfigError
    from monitor.pipeline.config import MonitorConfig

    f = tmp_path / "screen.toml"
    f.write_text("[screen]\n" + "".join(f"{k} = {v!r}\n" for k, v in over.items()))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ModelError, match=named):
            ScreenModel(load_params(f))
        with pytest.raises(ConfigError, match=f"{f}: \\[screen\\]: .*{named}"):
            MonitorConfig.load(f)
    assert main(["simulate", "--screen-params", str(f), "--duration", "1", "--out", str(tmp_path / "s.mcap")]) == 2
    assert not (tmp_path / "s.mcap").exists()
    assert 0.03 < float(np.max(2 * abs(ScreenModel(ScreenParams(force_n=5e6)).harmonic()[:3]))) < MAX_PP_M
