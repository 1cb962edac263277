"""The add-on's flow-curve image (numpy only): every curve spans the rate axis, the mixture is drawn last and, given
a width, thicker than its constituents."""

import numpy as np

from saucepan.blending import blend
from saucepan.plotting import flow_curve_image


def _mask(img, rgb):
    return np.all(np.abs(img[..., :3] - np.array(rgb)) < 1e-3, axis=-1)


def test_curves_span_the_rate_axis_and_the_mixture_is_on_top_and_thicker(library):
    ho, my = library.resolve("Ho"), library.resolve("My")
    mix = blend([ho, my], [0.5, 0.5], "nonlinear")
    thin = flow_curve_image([(ho, "#FF0000"), (my, "#00FF00"), (mix, "#FFFFFF")], 256, 160)
    thick = flow_curve_image([(ho, "#FF0000"), (my, "#00FF00"), (mix, "#FFFFFF", 3)], 256, 160)
    for img in (thin, thick):
        for rgb in ((1, 0, 0), (0, 1, 0), (1, 1, 1)):
            cols = np.nonzero(_mask(img, rgb).any(0))[0]
            assert cols.min() <= 1 and cols.max() >= 254, (rgb, cols.min(), cols.max())  # 1 to 200 /s
    assert _mask(thick, (1, 1, 1)).sum() > 1.3 * _mask(thin, (1, 1, 1)).sum()
    # at 10 /s the mixture needs less stress than honey or mayonnaise (the paper's point: it flows more easily),
    # so its curve is below both (row 0 is the image's bottom)
    x10 = int(round(np.log10(10) / np.log10(200) * 255))
    rows = {rgb: np.nonzero(_mask(thin, rgb)[:, x10])[0].mean() for rgb in ((1, 0, 0), (0, 1, 0), (1, 1, 1))}
    assert rows[(1, 1, 1)] < min(rows[(1, 0, 0)], rows[(0, 1, 0)]) - 10
