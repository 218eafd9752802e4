#!/usr/bin/env python3
"""Writes sky.hdr: the sunlit-glass scene's environment, a clear afternoon
sky without its sun (the scene's `sun` light is the sun; an image's sun
would be a few texels, sampled far worse).

Equirectangular, 512 x 256, linear Rec. 709 radiance in W / (sr m^2),
Radiance RGBE (.hdr) with flat scanlines. Image centre = the horizon toward
-z, right half toward +x, top row the zenith (the convention of
scenes/README.md, "Environment light"). The sky: a blue zenith brightening
toward a hazy horizon, a glow around the sun's direction (elevation 35,
azimuth 300 degrees, as the scene's sun), three soft clouds, and below the
horizon a grey-green ground of albedo 0.12 lit by sun and sky.

Run from the repository's root: python3 scenes/sunlit-glass/make_sky.py
"""
import math
import os
import struct

import numpy as np

W, H = 512, 256
SUN_ELEVATION, SUN_AZIMUTH = 35.0, 300.0  # degrees, as in scene.toml


def direction(el, az):
    el, az = math.radians(el), math.radians(az)
    return np.array([math.sin(az) * math.cos(el), math.sin(el), -math.cos(az) * math.cos(el)])


def main():
    v = (np.arange(H) + 0.5) / H
    u = (np.arange(W) + 0.5) / W
    theta = np.pi * v[:, None] * np.ones((1, W))
    phi = 2 * np.pi * (u[None, :] - 0.5) * np.ones((H, 1))
    d = np.stack([np.sin(theta) * np.sin(phi), np.cos(theta), -np.sin(theta) * np.cos(phi)], axis=-1)
    up = d[..., 1]
    sun = direction(SUN_ELEVATION, SUN_AZIMUTH)
    cos_sun = np.clip(d @ sun, -1.0, 1.0)

    zenith = np.array([0.10, 0.20, 0.45])
    horizon = np.array([0.55, 0.62, 0.70])
    t = np.clip(up, 0.0, 1.0) ** 0.45
    sky = horizon * (1 - t[..., None]) + zenith * t[..., None]
    # Forward scattering around the sun (not the sun itself).
    glow = 1.6 * np.exp((cos_sun - 1.0) / 0.02) + 0.35 * np.exp((cos_sun - 1.0) / 0.25)
    sky = sky + glow[..., None] * np.array([1.0, 0.92, 0.78])
    # Soft clouds: bright, slightly warm blobs.
    for el, az, size, gain in ((22, 60, 0.010, 1.4), (48, 150, 0.016, 1.1), (15, 320, 0.008, 1.7)):
        c = np.clip(d @ direction(el, az), -1, 1)
        sky = sky + (gain * np.exp((c - 1.0) / size))[..., None] * np.array([1.0, 0.98, 0.95])
    # The ground: Lambertian albedo 0.12 (grey-green) under the sun's
    # irradiance on it (1000 W/m^2 facing the sun) and the sky's.
    ground_albedo = np.array([0.10, 0.13, 0.09])
    e_ground = 1000.0 * math.sin(math.radians(SUN_ELEVATION)) / 683.0 * 0.9 + 1.2
    ground = ground_albedo * e_ground / math.pi
    blend = np.clip(up / 0.01 + 0.5, 0.0, 1.0)[..., None]  # a one-texel soft horizon
    image = sky * blend + ground * (1 - blend)
    write_hdr(os.path.join(os.path.dirname(os.path.abspath(__file__)), "sky.hdr"), image.astype(np.float32))


def write_hdr(path, rgb):
    h, w, _ = rgb.shape
    m = rgb.max(axis=-1)
    e = np.zeros(m.shape, dtype=np.int32)
    mant = np.zeros(m.shape)
    nz = m > 1e-32
    mant[nz], e[nz] = np.frexp(m[nz])
    scale = np.where(nz, mant * 256.0 / np.where(nz, m, 1.0), 0.0)
    out = np.zeros((h, w, 4), dtype=np.uint8)
    out[..., :3] = np.clip(rgb * scale[..., None], 0, 255).astype(np.uint8)
    out[..., 3] = np.where(nz, e + 128, 0).astype(np.uint8)
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n")
        f.write(f"-Y {h} +X {w}\n".encode())
        f.write(out.tobytes())
    os.replace(tmp, path)


if __name__ == "__main__":
    main()
