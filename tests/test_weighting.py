import numpy as np
import pytest
from sklearn.utils.class_weight import compute_sample_weight

from navfail.weighting import SCHEMES, sample_weights

C = np.array([0.0, 0.0, 1.0, 5.0, 25.0])
CTX = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [0.5, 0.2, 0.1],
                [1.0, 0.0, 0.5], [0.2, 0.9, 1.0]])


def unit(w):
    return w / w.mean()


@pytest.mark.parametrize("scheme", SCHEMES)
def test_unit_mean_and_positive(scheme):
    w = sample_weights(scheme, C, CTX)
    assert w.mean() == pytest.approx(1.0)
    assert np.all(w > 0)


def test_fixed_formula():
    np.testing.assert_allclose(sample_weights("fixed", C), unit(1 + 2.0 * C))
    np.testing.assert_allclose(sample_weights("fixed", C, lam=0.5), unit(1 + 0.5 * C))
    np.testing.assert_allclose(sample_weights("fixed", C, lam=0), np.ones(5))


def test_dynamic_and_adaptive_formulas():
    V, U, P = CTX.T
    cdyn = C * (1 + 0.5 * V + 1.0 * U + 1.5 * P)
    np.testing.assert_allclose(sample_weights("dynamic", C, CTX), unit(1 + 2.0 * cdyn))
    lam_i = 1.5 * (1 + 1.0 * U + 2.0 * P)
    np.testing.assert_allclose(sample_weights("adaptive", C, CTX), unit(1 + lam_i * cdyn))
    # coefficient scale multiplies every context coefficient
    s = 0.5
    cdyn_s = C * (1 + s * (0.5 * V + 1.0 * U + 1.5 * P))
    lam_s = 1.5 * (1 + s * (1.0 * U + 2.0 * P))
    np.testing.assert_allclose(sample_weights("adaptive", C, CTX, coef_scale=s),
                               unit(1 + lam_s * cdyn_s))


def test_adaptive_with_zero_context_equals_fixed_with_lam0():
    np.testing.assert_allclose(sample_weights("adaptive", C, np.zeros((5, 3))),
                               sample_weights("fixed", C, lam=1.5))


def test_class_balanced_matches_sklearn():
    y = (C > 0).astype(int)
    np.testing.assert_allclose(sample_weights("class_balanced", C),
                               unit(compute_sample_weight("balanced", y)))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"scheme": "magic"}, "scheme: unknown 'magic'; allowed: none, class_balanced"),
        ({"scheme": "fixed", "lam": -1.0}, "lam: must be a finite number >= 0"),
        ({"scheme": "fixed", "lam": float("nan")}, "lam"),
        ({"scheme": "dynamic", "gamma": -0.1}, "gamma"),
        ({"scheme": "adaptive", "rho": -2}, "rho"),
        ({"scheme": "fixed", "alpha": 1.0}, "alpha: unknown setting; allowed: lam"),
        ({"scheme": "dynamic", "context": None}, "context: the dynamic"),
        ({"scheme": "dynamic", "context": np.zeros((4, 3))}, r"context: must have shape \(5, 3\)"),
        ({"scheme": "adaptive", "context": np.full((5, 3), np.nan)}, "context: contains NaN"),
        ({"scheme": "adaptive", "context": np.full((5, 3), 2.0)}, r"context: V, U and P"),
        ({"scheme": "fixed", "cost": np.array([-1.0])}, "cost: must be finite and >= 0"),
        ({"scheme": "fixed", "cost": np.zeros((2, 2))}, "cost: must be one-dimensional"),
        ({"scheme": "class_balanced", "cost": np.zeros(3)}, "both classes"),
        ({"scheme": "class_balanced", "target": np.ones(2)}, "target: shape"),
    ],
)
def test_bad_input_names_the_argument(kwargs, match):
    kw = {"cost": C, "context": CTX} | kwargs
    scheme = kw.pop("scheme")
    with pytest.raises(ValueError, match=match):
        sample_weights(scheme, **kw)


def test_weighting_config_rejects_unknown_fields():
    from navfail.weighting import weight_fn_from_config

    with pytest.raises(ValueError,
                       match=r"weighting\.param: unknown setting; allowed: params, scheme"):
        weight_fn_from_config({"scheme": "fixed", "param": {"lam": 9.0}})


def test_code_defaults_equal_the_weighting_configs():
    """train.py and reproduce.py read configs/weighting/*.yaml; the Python API's defaults
    (navfail.weighting.DEFAULTS) are pinned to the same values."""
    from omegaconf import OmegaConf

    from navfail.weighting import DEFAULTS
    from tests.conftest import ROOT

    files = sorted((ROOT / "configs" / "weighting").glob("*.yaml"))
    assert {f.stem for f in files} == set(DEFAULTS)
    for f in files:
        cfg = OmegaConf.to_container(OmegaConf.load(f))
        assert cfg["scheme"] == f.stem
        assert (cfg.get("params") or {}) == DEFAULTS[f.stem], f.stem
