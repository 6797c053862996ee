"""Per-pixel agreement of a clothc render with a Mitsuba 3 render of the same scene.

    clothc render pipelines/scenes/sphere-on-plane.ron -o /tmp/ours.exr
    python crates/render/benches/mitsuba_sphere_on_plane.py scalar_rgb 256 0 /tmp/mi.exr
    python crates/render/benches/compare_exr.py /tmp/ours.exr /tmp/mi.exr

The z-score uses clothc's per-pixel variance of the mean (its EXR's `variance.*`
channels) twice, standing in for Mitsuba's: Mitsuba renders 4x the samples but
with an independent sampler, so this is a conservative guess, not an estimate.
"""
import sys

import mitsuba as mi
import numpy as np

mi.set_variant("scalar_rgb")


def load(path):
    b = mi.Bitmap(path)
    names = [b.struct_()[i].name for i in range(b.channel_count())]
    arr = np.array(b, copy=False).reshape(b.height(), b.width(), b.channel_count())
    return {n: arr[..., i] for i, n in enumerate(names)}


def rgb(d, prefix=""):
    return np.stack([d[prefix + "R"], d[prefix + "G"], d[prefix + "B"]], -1)


ours, theirs = load(sys.argv[1]), load(sys.argv[2])
a, m, v = rgb(ours), rgb(theirs), rgb(ours, "variance.")
z = (a - m) / np.sqrt(2 * v + 1e-12)
print("image mean: clothc", a.mean((0, 1)), "mitsuba", m.mean((0, 1)))
print("mean |difference| / mean: %.4f" % (np.abs(a - m).mean() / m.mean()))
print("values with |z| > 4: %.4f %%, mean z %.3f, rms z %.3f"
      % (100 * (np.abs(z) > 4).mean(), z.mean(), np.sqrt((z ** 2).mean())))
