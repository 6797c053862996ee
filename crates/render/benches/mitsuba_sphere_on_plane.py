"""Mitsuba 3 side of the issue-6 renderer benchmark.

Renders the same scene as pipelines/scenes/sphere-on-plane.ron (512x512, 64 spp,
diffuse sphere on a plane, point light + constant environment) with Mitsuba 3's
path tracer and prints wall time and samples/s, plus the image mean so the two
renderers can be checked to agree.

    python3 -m venv venv && venv/bin/pip install mitsuba numpy
    venv/bin/python crates/render/benches/mitsuba_sphere_on_plane.py scalar_rgb
    # llvm_ad_rgb needs LLVM: apt-get install libllvm19 and
    DRJIT_LIBLLVM_PATH=/usr/lib/llvm-19/lib/libLLVM-19.so \
        venv/bin/python crates/render/benches/mitsuba_sphere_on_plane.py llvm_ad_rgb

Depth: clothc's max_depth counts scattering events (pbrt-v4); Mitsuba's counts
path segments, so clothc max_depth 8 == Mitsuba max_depth 9 (rr_depth 3 -> 4).
Options: [variant] [spp] [threads] [out.exr]
"""
import sys
import time

import mitsuba as mi


def scene_dict(sampler="independent", spp=64, max_depth=9):
    """The benchmark scene as Mitsuba's dictionary (after mi.set_variant)."""
    T = mi.ScalarTransform4f
    return {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": max_depth, "rr_depth": 4},
        "sensor": {
            "type": "perspective",
            "fov": 40, "fov_axis": "x",
            "to_world": T().look_at(origin=[0, 1.5, 4], target=[0, 0.5, 0], up=[0, 1, 0]),
            "film": {"type": "hdrfilm", "width": 512, "height": 512, "rfilter": {"type": "box"}},
            "sampler": {"type": sampler, "sample_count": spp},
        },
        "sphere": {
            "type": "sphere", "center": [0, 0.5, 0], "radius": 0.5,
            "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.8, 0.8, 0.8]}},
        },
        "floor": {
            "type": "rectangle",
            "to_world": T().rotate([1, 0, 0], -90).scale([10, 10, 1]),
            "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.5, 0.5, 0.5]}},
        },
        "light": {"type": "point", "position": [2, 4, 2], "intensity": {"type": "rgb", "value": [30, 30, 30]}},
        "env": {"type": "constant", "radiance": {"type": "rgb", "value": [0.3, 0.35, 0.4]}},
    }


if __name__ == "__main__":
    variant = sys.argv[1] if len(sys.argv) > 1 else "scalar_rgb"
    spp = int(sys.argv[2]) if len(sys.argv) > 2 else 64
    threads = int(sys.argv[3]) if len(sys.argv) > 3 else 0
    out = sys.argv[4] if len(sys.argv) > 4 else None
    mi.set_variant(variant)
    if threads > 0:
        import drjit as dr
        dr.set_thread_count(threads)

    scene = mi.load_dict(scene_dict(spp=spp))

    # Warm-up (JIT compilation for llvm variants, thread pool start-up) at 1 spp.
    img = mi.render(scene, spp=1)
    if variant.startswith("llvm"):
        import drjit as dr
        dr.eval(img); dr.sync_thread()

    t = time.perf_counter()
    img = mi.render(scene, spp=spp)
    if variant.startswith("llvm"):
        import drjit as dr
        dr.eval(img); dr.sync_thread()
    dt = time.perf_counter() - t
    import numpy as np
    a = np.array(img)
    print(f"mitsuba {mi.__version__} {variant}: 512x512 {spp} spp in {dt:.2f} s, "
          f"{512 * 512 * spp / dt / 1e6:.3f} M samples/s, image mean {a[..., :3].mean(axis=(0, 1))}")
    if out:
        mi.util.write_bitmap(out, img)
