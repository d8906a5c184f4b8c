"""Which kernel lets the pressurised cubic lattice rest: bulk and free-surface stiffness.

The DFSPH pressure force -sum_j V (k_i + k_j) grad W_ij is the constraint force of the density
constraints C_i = sum_j V W_ij <= 1 with multipliers k_i (docs/quiet_rest.md, third session). On
the constraint manifold a small displacement u has the stiffness sum_pairs (k_i + k_j) V Hess W
(the Hessian of sum_i k_i C_i), restricted to the motions that keep every active C_i fixed. A
negative eigenvalue is a rest state that is not stable: the mode grows at sqrt(|K|)/Delta.

1. Bulk (`python3 kernel_stability.py bulk`): uniform k, infinite lattice, every wave vector of the
   Brillouin zone. Prints the lattice sum sum Delta^3 W (the rest density a particle reads with
   V = Delta^3) and the most negative stiffness (units k V / Delta^5, number density 1/Delta^3)
   for the simple cubic (sc), body-centred (bcc) and face-centred (fcc) lattices, at h/Delta from
   1.9 to 2.3, for the cubic B-spline (cubic) and Wendland C2, C4, C6.
2. Free surface (`python3 kernel_stability.py surface`): a slab of 12 moving cubic layers on a
   fixed 13th, periodic in x and z with in-plane wave vector (kx, kz). The top layer is under-
   dense (k = 0, no constraint); the multipliers of the others are the force balance of a resting
   column (on the cubic lattice a staircase: 0, 1, 1, 2, 2, ... in units g/(V s)). Prints the
   most negative stiffness, its wave vector and the share of the mode in the top four layers.

Measured results (h = 2 Delta, the crate's): see docs/quiet_rest.md, fifth session.
"""
import itertools
import sys

import numpy as np

PI = np.pi


def kernel(name, h):
    """W(r), g(r) = W'(r)/r and g'(r) for support h (numerical derivatives for C4 and C6)."""
    if name == "cubic":
        s = 8 / (PI * h**3)

        def W(r):
            q = r / h
            return s * np.where(q <= 0.5, 6 * q**3 - 6 * q * q + 1, np.where(q < 1, 2 * (1 - q) ** 3, 0.0))

        def dW(r):
            q = r / h
            return s / h * np.where(q <= 0.5, 18 * q * q - 12 * q, np.where(q < 1, -6 * (1 - q) ** 2, 0.0))

        def d2W(r):
            q = r / h
            return s / h**2 * np.where(q <= 0.5, 36 * q - 12, np.where(q < 1, 12 * (1 - q), 0.0))
    else:
        f, norm = {
            "wc2": (lambda q: (1 - q) ** 4 * (1 + 4 * q), 21 / (2 * PI)),
            "wc4": (lambda q: (1 - q) ** 6 * (1 + 6 * q + 35 / 3 * q * q), 495 / (32 * PI)),
            "wc6": (lambda q: (1 - q) ** 8 * (1 + 8 * q + 25 * q * q + 32 * q**3), 1365 / (64 * PI)),
        }[name]
        s = norm / h**3
        eps = 1e-5

        def W(r):
            q = np.minimum(r / h, 1.0)
            return s * np.where(r < h, f(q), 0.0)

        def dW(r):
            return (W(r + eps) - W(np.maximum(r - eps, 0))) / (r + eps - np.maximum(r - eps, 0))

        def d2W(r):
            return (W(r + eps) - 2 * W(r) + W(np.maximum(r - eps, 0))) / eps**2

    g = lambda r: dW(r) / r
    gp = lambda r: (d2W(r) - dW(r) / r) / r
    return W, g, gp


def hessian(g, gp, d, r):
    """Hess W at offset d (|d| = r): g'(r) r e e^T + g(r) I."""
    e = d / r
    return gp(r) * r * np.outer(e, e) + g(r) * np.eye(3)


def lowest_constrained(Km, G):
    """Smallest eigenvalue of Km on the null space of G (and its eigenvector)."""
    _, sv, vh = np.linalg.svd(G)
    rank = (sv > 1e-8 * sv.max()).sum()
    basis = vh[rank:].conj().T
    Kp = basis.conj().T @ Km @ basis
    ev, vec = np.linalg.eigh((Kp + Kp.conj().T) / 2)
    return ev[0], basis @ vec[:, 0]


def bulk(name, lattice, h, samples=17):
    W, g, gp = kernel(name, h)
    a = {"sc": 1.0, "bcc": 2 ** (1 / 3), "fcc": 4 ** (1 / 3)}[lattice]
    basis = {"sc": [(0, 0, 0)], "bcc": [(0, 0, 0), (0.5, 0.5, 0.5)],
             "fcc": [(0, 0, 0), (0.5, 0.5, 0), (0.5, 0, 0.5), (0, 0.5, 0.5)]}[lattice]
    n = int(np.ceil(h / a)) + 2
    pts = np.array([a * np.add((i, j, k), b) for i, j, k in itertools.product(range(-n, n + 1), repeat=3)
                    for b in basis if 1e-9 < np.linalg.norm(a * np.add((i, j, k), b)) < h])
    r = np.linalg.norm(pts, axis=1)
    lattice_sum = W(np.zeros(1))[0] + W(r).sum()
    H = np.array([hessian(g, gp, d, rr) for d, rr in zip(pts, r)])
    grad = (g(r))[:, None] * pts
    worst = (np.inf, None)
    ks = np.linspace(-2 * PI / a, 2 * PI / a, samples)
    for k in itertools.product(ks, repeat=3):
        k = np.array(k)
        if np.linalg.norm(k) < 1e-6:
            continue
        phase = pts @ k
        D = np.einsum("n,nij->ij", 1 - np.cos(phase), H)
        d = np.einsum("n,ni->i", np.sin(phase), grad)
        if np.linalg.norm(d) > 1e-6 * np.abs(D).max():
            low, _ = lowest_constrained(D.astype(complex), d[None, :].astype(complex))
        else:
            low = np.linalg.eigvalsh(D)[0]
        if low < worst[0]:
            worst = (low, np.round(k, 2))
    return lattice_sum, worst


def surface(name, layers=12, samples=9):
    h = 2.0
    W, g, gp = kernel(name, h)
    pos = np.array([(0.0, -t, 0.0) for t in range(layers + 1)])  # the last one fixed
    pairs = []
    for t in range(layers + 1):
        for u in range(layers + 1):
            for a, b in itertools.product(range(-3, 4), repeat=2):
                d = pos[t] - (pos[u] + np.array([a, 0, b]))
                r = np.linalg.norm(d)
                if 1e-9 < r < h:
                    pairs.append((t, u, d, r, a, b))
    # Multipliers of a resting column: vertical force balance of the moving layers, k_top = 0.
    A = np.zeros((layers, layers + 1))
    for t, u, d, r, a, b in pairs:
        if t < layers:
            A[t, t] += -g(r) * d[1]
            A[t, u] += -g(r) * d[1]
    k = np.concatenate([[0.0], np.linalg.lstsq(A[:, 1:], np.ones(layers), rcond=None)[0]])
    worst = (np.inf, None, None)
    for kx, kz in itertools.product(np.linspace(0, PI, samples), repeat=2):
        n = 3 * layers
        Km = np.zeros((n, n), complex)
        G = np.zeros((layers, n), complex)
        for t, u, d, r, a, b in pairs:
            if t >= layers:
                continue
            phase = np.exp(-1j * (kx * a + kz * b))
            Hd = hessian(g, gp, d, r) * (k[t] + k[u])
            Km[3 * t:3 * t + 3, 3 * t:3 * t + 3] += Hd
            gd = g(r) * d
            G[t, 3 * t:3 * t + 3] += gd
            if u < layers:
                Km[3 * t:3 * t + 3, 3 * u:3 * u + 3] -= Hd * phase
                G[t, 3 * u:3 * u + 3] -= gd * phase
        low, vec = lowest_constrained(Km, G[1:])  # the top layer is not a constraint
        if low < worst[0]:
            share = (np.abs(vec.reshape(layers, 3)) ** 2).sum(1)
            worst = (low, (round(kx, 2), round(kz, 2)), np.round(share[:4] / share.sum(), 2))
    return k[:5], worst


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else "bulk"
    if what == "bulk":
        for name in ["cubic", "wc2", "wc4", "wc6"]:
            for lattice in ["sc", "bcc", "fcc"]:
                for h in [1.9, 2.0, 2.1, 2.2, 2.3]:
                    s, (low, k) = bulk(name, lattice, h)
                    print(f"{name} {lattice} h/Delta={h}: sum Delta^3 W = {s:.4f}, lowest stiffness {low:+.4f} at k = {k}")
    else:
        for name in ["cubic", "wc2"]:
            k, (low, kv, share) = surface(name)
            print(f"{name}: multipliers {np.round(k, 3)}, lowest stiffness {low:+.3f} at (kx, kz) = {kv}, top-four-layer shares {share}")
