import numpy as np
import pytest

from cmoffset.errors import ConfigError
from cmoffset.frames import af_to_srf_covariance, af_to_srf_vector, srf_from_af_matrix, srf_to_af_vector


def test_default_mapping_is_grace_convention():
    # X_AF = Y_SRF, Y_AF = Z_SRF, Z_AF = X_SRF: a unit vector along AF x is SRF +Y.
    assert np.array_equal(af_to_srf_vector([1, 0, 0]), [0, 1, 0])
    assert np.array_equal(af_to_srf_vector([0, 1, 0]), [0, 0, 1])
    assert np.array_equal(af_to_srf_vector([0, 0, 1]), [1, 0, 0])


def test_round_trip_and_covariance():
    v = np.array([[1.0, -2.0, 3.0], [4.0, 5.0, -6.0]])
    assert np.array_equal(srf_to_af_vector(af_to_srf_vector(v)), v)
    cov = np.diag([1.0, 4.0, 9.0])
    # AF x variance (1) belongs to SRF Y, AF y (4) to SRF Z, AF z (9) to SRF X.
    assert np.array_equal(np.diag(af_to_srf_covariance(cov)), [9.0, 1.0, 4.0])


@pytest.mark.parametrize("bad", [{"x": "+Y", "y": "+Y", "z": "+X"}, {"x": "+Q", "y": "+Z", "z": "+X"},
                                 {"x": "-Y", "y": "+Z", "z": "+X"}, {"x": "+Y", "y": "+Z"}])
def test_bad_mapping_is_named(bad):
    with pytest.raises(ConfigError, match="af_to_srf"):
        srf_from_af_matrix(bad)
