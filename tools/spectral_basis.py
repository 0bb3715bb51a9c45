#!/usr/bin/python3
"""Generates engine/src/physics/spectral_basis.inc: the spectra the engine lifts RGB colours to.

Three reflectance spectra B_r, B_g, B_b on 360..830 nm (linear between 5 nm nodes) such that
  * B_r + B_g + B_b = 1 at every wavelength, each B_i >= 0, so rgb in [0, 1]^3 lifts to the
    reflectance r B_r + g B_g + b B_b, bounded in [0, 1], and grey stays flat;
  * lit by the white illuminant W and seen through the CIE 1931 observer, B_i has Rec.709
    colour e_i, so every RGB colour round-trips exactly at rest;
  * they are as smooth as possible, so products of spectra (light bouncing between coloured
    surfaces) stay close to products of RGB colours.
The white illuminant W is a Planck spectrum times 1 + k exp(-((lambda - 540 nm) / 45 nm)^2 / 2), a
gentle green bump that lifts it off the Planckian locus, with the temperature and bump solved so that W has exactly the D65 white point's chromaticity (Rec.709
white), normalised to luminance Y = 1.

The B_i are softmax(z_i) of smooth logits z_i, which makes the bounds and the partition of unity
hold by construction; Levenberg-Marquardt finds the smoothest logits that meet the colour
constraints. The colour-matching functions are the multi-lobe Gaussian fit of Wyman, Sloan and
Shirley (2013), the same formula the engine evaluates.

Run: /usr/bin/python3 tools/spectral_basis.py > engine/src/physics/spectral_basis.inc
"""
import sys

import numpy as np

H, C, KB = 6.62607015e-34, 299792458.0, 1.380649e-23
LO, HI, STEP = 360.0, 830.0, 5.0
NODES = np.arange(LO, HI + 0.5 * STEP, STEP)
FINE = np.arange(LO, HI + 1e-9, 0.25)  # quadrature grid


def lobe(lam, mu, s1, s2):
    s = np.where(lam < mu, s1, s2)
    return np.exp(-0.5 * ((lam - mu) / s) ** 2)


def cmf(lam):
    x = (1.056 * lobe(lam, 599.8, 37.9, 31.0) + 0.362 * lobe(lam, 442.0, 16.0, 26.7)
         - 0.065 * lobe(lam, 501.1, 20.4, 26.2))
    y = 0.821 * lobe(lam, 568.8, 46.9, 40.5) + 0.286 * lobe(lam, 530.9, 16.3, 31.1)
    z = 1.217 * lobe(lam, 437.0, 11.8, 36.0) + 0.681 * lobe(lam, 459.0, 26.0, 13.8)
    return np.stack([x, y, z])


def planck(lam_nm, kelvin):
    lam = lam_nm * 1e-9
    """Per nm of wavelength, as the engine evaluates it."""
    return 1e-9 * 2 * H * C * C / lam ** 5 / np.expm1(H * C / (lam * KB * kelvin))


def xyz_to_rec709():
    prim = {"r": (0.64, 0.33), "g": (0.30, 0.60), "b": (0.15, 0.06)}
    white = (0.3127, 0.3290)
    cols = np.array([[x / y, 1.0, (1 - x - y) / y] for x, y in prim.values()]).T
    w = np.array([white[0] / white[1], 1.0, (1 - white[0] - white[1]) / white[1]])
    scale = np.linalg.solve(cols, w)
    return np.linalg.inv(cols * scale)


def tilt(lam, k):
    return 1.0 + k * np.exp(-0.5 * ((lam - 540.0) / 45.0) ** 2)


def trapz_weights(grid):
    w = np.full(grid.size, grid[1] - grid[0])
    w[0] = w[-1] = 0.5 * (grid[1] - grid[0])
    return w


QW = trapz_weights(FINE)
CMF = cmf(FINE)


def chromaticity(spd):
    xyz = CMF @ (QW * spd)
    return xyz[:2] / xyz.sum(), xyz


def solve_white():
    target = np.array([0.3127, 0.3290])
    p = np.array([6504.0, 0.0])
    for _ in range(50):
        f = chromaticity(planck(FINE, p[0]) * tilt(FINE, p[1]))[0] - target
        jac = np.empty((2, 2))
        for j, h in enumerate((1.0, 1e-4)):
            q = p.copy()
            q[j] += h
            jac[:, j] = (chromaticity(planck(FINE, q[0]) * tilt(FINE, q[1]))[0] - target - f) / h
        p = p - np.linalg.solve(jac, f)
        if np.abs(f).max() < 1e-13:
            break
    spd = planck(FINE, p[0]) * tilt(FINE, p[1])
    norm = 1.0 / (CMF[1] @ (QW * spd))
    return p[0], p[1], norm


def interp_matrix():
    """A[f, k]: the piecewise-linear interpolation of node values at fine wavelength f."""
    a = np.zeros((FINE.size, NODES.size))
    pos = (FINE - LO) / STEP
    i = np.minimum(np.floor(pos).astype(int), NODES.size - 2)
    t = pos - i
    a[np.arange(FINE.size), i] = 1 - t
    a[np.arange(FINE.size), i + 1] = t
    return a


def solve_basis(white_fine):
    m = xyz_to_rec709()
    # G[c, k]: Rec.709 channel c of node k's hat function lit by W.
    g = m @ (CMF * (QW * white_fine)) @ interp_matrix()
    n = NODES.size
    d2 = np.zeros((n - 2, n))
    for r in range(n - 2):
        d2[r, r:r + 3] = (1.0, -2.0, 1.0)
    z = np.zeros((3, n))
    z[0] = (NODES - 560) / 60.0
    z[2] = -(NODES - 560) / 60.0
    lam_reg, w_c = 1.0, 1e4

    def residual(zz):
        e = np.exp(zz - zz.max(axis=0))
        b = e / e.sum(axis=0)
        cons = (g @ b.T - np.eye(3)).ravel()
        smooth = (d2 @ zz.T).T.ravel()
        gauge = zz.sum(axis=0)
        return np.concatenate([w_c * cons, lam_reg * smooth, gauge]), b

    def jacobian(zz, b):
        rows = []
        # d b_i[k] / d z_j[k] = b_i (delta_ij - b_j)
        jc = np.zeros((9, 3 * n))
        for i in range(3):
            for j in range(3):
                db = b[i] * ((i == j) - b[j])
                for c in range(3):
                    jc[3 * c + i, j * n:(j + 1) * n] += g[c] * db
        rows.append(w_c * jc)
        js = np.zeros((3 * (n - 2), 3 * n))
        for i in range(3):
            js[i * (n - 2):(i + 1) * (n - 2), i * n:(i + 1) * n] = lam_reg * d2
        rows.append(js)
        rows.append(np.hstack([np.eye(n)] * 3))
        return np.vstack(rows)

    mu = 1e-3
    r, b = residual(z)
    cost = r @ r
    for _ in range(400):
        jac = jacobian(z, b)
        step = np.linalg.solve(jac.T @ jac + mu * np.eye(3 * n), -jac.T @ r)
        z_new = z + step.reshape(3, n)
        r_new, b_new = residual(z_new)
        if r_new @ r_new < cost:
            z, r, b, cost = z_new, r_new, b_new, r_new @ r_new
            mu = max(mu * 0.3, 1e-9)
            if np.linalg.norm(step) < 1e-12:
                break
        else:
            mu *= 10.0
    err = np.abs(g @ b.T - np.eye(3)).max()
    return b, err


def hue_table():
    """HSV hue (degrees) of each monochromatic colour in Rec.709 from HUE_LO to HUE_HI nm, the
    range on which it falls monotonically from blue-violet to red."""
    m = xyz_to_rec709()
    lam = np.arange(HUE_LO, HUE_HI + 0.5 * STEP, STEP)
    rgb = m @ cmf(lam)
    hues = []
    for r, g, b in rgb.T:
        hi, lo = max(r, g, b), min(r, g, b)
        ch = hi - lo
        if hi == r:
            h = ((g - b) / ch) % 6.0
        elif hi == g:
            h = (b - r) / ch + 2.0
        else:
            h = (r - g) / ch + 4.0
        hues.append(60.0 * h)
    hues = np.array(hues)
    assert np.all(np.diff(hues) < 0.0), "hue must fall monotonically"
    return lam, hues


HUE_LO, HUE_HI = 440.0, 610.0


def main():
    kelvin, k, norm = solve_white()
    white_fine = norm * planck(FINE, kelvin) * tilt(FINE, k)
    basis, err = solve_basis(white_fine)
    out = sys.stdout
    out.write("/* Generated by tools/spectral_basis.py; do not edit. */\n")
    out.write("/* Round-trip error of the basis at generation: %.2e. */\n" % err)
    out.write("#define REL_WHITE_KELVIN %.17g\n" % kelvin)
    out.write("#define REL_WHITE_BUMP %.17g\n" % k)
    out.write("#define REL_WHITE_NORM %.17g\n" % norm)
    out.write("#define REL_BASIS_NODES %d\n" % NODES.size)
    out.write("static const float rel_basis_table[REL_BASIS_NODES][3] = {\n")
    for kk in range(NODES.size):
        out.write("    {%.9ef, %.9ef, %.9ef}, /* %g nm */\n"
                  % (basis[0, kk], basis[1, kk], basis[2, kk], NODES[kk]))
    out.write("};\n")
    m = xyz_to_rec709()
    out.write("static const double rel_xyz_to_rec709[3][3] = {\n")
    for row in m:
        out.write("    {%.17g, %.17g, %.17g},\n" % tuple(row))
    out.write("};\n")
    lam, hues = hue_table()
    out.write("#define REL_HUE_LO_NM %.1f\n#define REL_HUE_STEP_NM %.1f\n" % (HUE_LO, STEP))
    out.write("#define REL_HUE_NODES %d\n" % lam.size)
    out.write("static const double rel_hue_table[REL_HUE_NODES] = {\n")
    for l, h in zip(lam, hues):
        out.write("    %.9f, /* %g nm */\n" % (h, l))
    out.write("};\n")
    sys.stderr.write("white %.3f K tilt %.5f; basis error %.2e, min %.3e\n"
                     % (kelvin, k, err, basis.min()))


if __name__ == "__main__":
    main()
