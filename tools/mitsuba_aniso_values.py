"""Mitsuba 3's anisotropic roughconductor / roughdielectric values at chosen directions,
printed as the Rust table `MITSUBA` of src/bsdf/anisotropic/tests.rs (eval includes the cosine at
wo; the frame is s = x, t = y, n = z).

    /work/mitsuba-venv/bin/python tools/mitsuba_aniso_values.py
"""
import math

import drjit as dr
import mitsuba as mi

dr.set_thread_count(1)
mi.set_variant("scalar_rgb")


def d(th, ph):
    th, ph = math.radians(th), math.radians(ph)
    return [math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th)]


def si_at(wi):
    si = dr.zeros(mi.SurfaceInteraction3f)
    si.sh_frame = mi.Frame3f([1, 0, 0], [0, 1, 0], [0, 0, 1])
    si.n = [0, 0, 1]
    si.wi = mi.Vector3f(wi)
    return si


REFLECT = [((30, 10), (45, 200)), ((60, 80), (20, 250)), ((10, 0), (40, 180)), ((50, 135), (40, 300)), ((70, 90), (65, 270))]
REFRACT = [((30, 10), (150, 200)), ((160, 80), (20, 250)), ((140, 30), (170, 200)), ((20, 90), (165, 260))]
ETA, K = [0.143036, 0.375307, 1.44205], [3.983, 2.38556, 1.60336]
print("// (plugin, distribution, transport, wi (theta, phi deg), wo, eval rgb, pdf wi->wo)")
for dist in ["ggx", "beckmann"]:
    cases = [
        ("conductor", mi.load_dict({"type": "roughconductor", "distribution": dist, "alpha_u": 0.05, "alpha_v": 0.3,
                                     "eta": {"type": "rgb", "value": ETA}, "k": {"type": "rgb", "value": K}}), REFLECT),
        ("dielectric", mi.load_dict({"type": "roughdielectric", "distribution": dist, "alpha_u": 0.05, "alpha_v": 0.3,
                                      "int_ior": 1.5, "ext_ior": 1.0}), REFLECT + REFRACT),
    ]
    for name, b, pairs in cases:
        for wi, wo in pairs:
            for a, c in [(wi, wo), (wo, wi)]:
                for mode, mname in [(mi.TransportMode.Radiance, "Radiance"), (mi.TransportMode.Importance, "Importance")]:
                    if name == "conductor" and mname == "Importance":
                        continue
                    ctx = mi.BSDFContext(mode)
                    si = si_at(d(*a))
                    v = b.eval(ctx, si, mi.Vector3f(d(*c)))
                    p = b.pdf(ctx, si, mi.Vector3f(d(*c)))
                    print(f"    (\"{name}\", \"{dist}\", \"{mname}\", {a}, {c}, [{float(v[0]):e}, {float(v[1]):e}, {float(v[2]):e}], {float(p):e}),")
