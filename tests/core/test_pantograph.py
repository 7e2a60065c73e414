"""The pantograph chain: natural frequencies in closed form."""

import numpy as np
import pytest

from models.pantograph.model import PantographModel
from tests.helpers import short_line


def test_pantograph_natural_frequencies():
    """Two-mass chain: ω² are the eigenvalues of M⁻¹K, in closed form."""
    preset = short_line()
    pan = PantographModel(preset.pantograph)
    (m1, m2), (k1, k2) = preset.pantograph.masses, preset.pantograph.stiffnesses
    b = (k1 + k2) / m2 + k1 / m1
    c = k1 * k2 / (m1 * m2)
    w2 = np.array([(b - np.sqrt(b * b - 4 * c)) / 2, (b + np.sqrt(b * b - 4 * c)) / 2])
    assert pan.natural_frequencies() == pytest.approx(np.sqrt(w2) / (2 * np.pi), rel=1e-12)


