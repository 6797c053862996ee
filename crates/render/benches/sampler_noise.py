"""Noise per sample of clothc's sampler against Mitsuba 3's (issue 18).

Renders pipelines/scenes/sphere-on-plane.ron's scene (crates/render/benches/
mitsuba_sphere_on_plane.py builds Mitsuba's copy) at SPP samples with each of
Mitsuba's samplers and with clothc, and each renderer once more at REF_SPP with
two more seeds as its own reference (their mean). Prints, per image, the RMS of
its difference from that reference over all pixels and channels, the reference's
own noise taken out: E[(x - r)^2] = var x + var r, and var r is measured from the
two halves of the reference, var r = mean((r1 - r2)^2) / 4:

    rms = sqrt(mean((x - r)^2) - mean((r1 - r2)^2) / 4)

Each sampler at SPP with seeds 0 and 1; the printed figure is their mean. CLOTHC
names the clothc binary (default target/release/clothc), CLOTHC_TAG a name for it;
MAX_DEPTH (clothc's count of scattering events, default the scene's 8) shortens the
paths of both renderers, to see which bounces the noise comes from.

    python3 crates/render/benches/sampler_noise.py [SPP] [REF_SPP] [WORK_DIR]

Needs mitsuba and numpy (pip), clothc built (target/release/clothc) and, for the
LLVM variant used here, libLLVM (apt-get install libllvm19; DRJIT_LIBLLVM_PATH).
"""
import os
import subprocess
import sys

import numpy as np

spp = int(sys.argv[1]) if len(sys.argv) > 1 else 64
ref_spp = int(sys.argv[2]) if len(sys.argv) > 2 else 4096
work = sys.argv[3] if len(sys.argv) > 3 else "out/sampler-noise"
os.makedirs(work, exist_ok=True)
here = os.path.dirname(os.path.abspath(__file__))
root = os.path.normpath(os.path.join(here, "..", "..", ".."))
variant = os.environ.get("MITSUBA_VARIANT", "scalar_rgb")
depth = int(os.environ.get("MAX_DEPTH", "8"))
scene_file = os.path.join(root, "pipelines", "scenes", "sphere-on-plane.ron")
if depth != 8:
    text = open(scene_file).read().replace("max_depth: 8,", f"max_depth: {depth},")
    scene_file = os.path.join(work, f"sphere-on-plane-depth{depth}.ron")
    open(scene_file, "w").write(text)

import mitsuba as mi

mi.set_variant(variant)
sys.path.insert(0, here)
from mitsuba_sphere_on_plane import scene_dict  # noqa: E402 (the benchmark's own scene)


def mitsuba(sampler, n, seed):
    scene = mi.load_dict(scene_dict(sampler, n, depth + 1))
    return np.array(mi.render(scene, spp=n, seed=seed))[..., :3].astype(np.float64)


binary = os.environ.get("CLOTHC", os.path.join(root, "target", "release", "clothc"))
tag = os.environ.get("CLOTHC_TAG", "clothc")


def clothc(n, seed):
    out = os.path.join(work, f"{tag}-d{depth}-{n}-{seed}.exr")
    if not os.path.exists(out):
        subprocess.run([binary, "render",
                        scene_file,
                        "--spp", str(n), "--seed", str(seed), "--no-progress", "-o", out],
                       check=True, stdout=subprocess.DEVNULL)
    return np.array(mi.Bitmap(out))[..., :3].astype(np.float64)


class Reference:
    """The mean of two renders and its own noise variance, from their difference."""

    def __init__(self, r1, r2):
        self.image = 0.5 * (r1 + r2)
        self.var = np.mean((r1 - r2) ** 2) / 4.0

    def noise(self, x):
        return np.sqrt(max(np.mean((x - self.image) ** 2) - self.var, 0.0))


def cached_mitsuba(sampler, n, seed):
    path = os.path.join(work, f"mitsuba-{variant}-{sampler}-d{depth}-{n}-{seed}.npy")
    if not os.path.exists(path):
        np.save(path, mitsuba(sampler, n, seed))
    return np.load(path)


ref_m = Reference(cached_mitsuba("multijitter", ref_spp, 7919), cached_mitsuba("multijitter", ref_spp, 7920))
ref_c = Reference(clothc(ref_spp, 7919), clothc(ref_spp, 7920))
print(f"{variant}, 512x512, max depth {depth}, {spp} spp against {ref_spp}-spp references (seeds 7919, 7920)")
print(f"references: mean mitsuba {ref_m.image.mean():.5f}, clothc {ref_c.image.mean():.5f}; "
      f"own noise rms mitsuba {np.sqrt(ref_m.var):.5f}, clothc {np.sqrt(ref_c.var):.5f}")
samplers = os.environ.get("MITSUBA_SAMPLERS", "independent,stratified,multijitter,ldsampler")
for s in [s for s in samplers.split(",") if s]:
    vals = [ref_m.noise(mitsuba(s, spp, seed)) for seed in (0, 1)]
    print(f"mitsuba {s:12s} rms {np.mean(vals):.5f} (seeds {vals[0]:.5f}, {vals[1]:.5f})")
vals = [ref_c.noise(clothc(spp, seed)) for seed in (0, 1)]
print(f"{tag:20s} rms {np.mean(vals):.5f} (seeds {vals[0]:.5f}, {vals[1]:.5f})")
