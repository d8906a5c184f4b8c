# Issue 16 item 6 (docs/quiet_rest.md, eighth session): candidate Laplacians (Morris, Morris*3/M,
# MLS, tensor-corrected Morris C_i:Morris and its symmetric form, Fatehi-Manzari-type) on the sliding
# and on randomly perturbed cubic lattices. python3 laplacian_candidates.py (numpy, ~15 s)
import numpy as np
np.set_printoptions(precision=5, suppress=True)
H_SUP = 2.0; V = 1.0; ETA2 = 0.04; SIG = 1/np.pi
def W(r):
    return SIG*np.where(r<1, 1-1.5*r**2+0.75*r**3, np.where(r<2, 0.25*(2-r)**3, 0.0))
def dW(r):
    return SIG*np.where(r<1, -3*r+2.25*r**2, np.where(r<2, -0.75*(2-r)**2, 0.0))
NR = 7
idx = np.array(np.meshgrid(*[np.arange(-NR, NR+1)]*3, indexing='ij')).reshape(3, -1).T
i0 = np.where((idx == 0).all(1))[0][0]
def positions(s=0.0, a=0.0, rng=None):
    X = idx.astype(float).copy()
    X[:, 0] += np.mod(idx[:, 1]*s, 1.0)          # layer k shifted by k*s (mod lattice period)
    if a > 0:
        d = rng.uniform(-a, a, X.shape); d[i0] = 0; X += d
    return X
FIELDS = {'(y+1)^2': lambda X: (X[:,1]+1)**2, 'y2': lambda X: X[:,1]**2, 'x2': lambda X: X[:,0]**2, 'xy': lambda X: X[:,0]*X[:,1],
          'y': lambda X: X[:,1], 'x': lambda X: X[:,0]}
EXACT = {'(y+1)^2': 2.0, 'y2': 2.0, 'x2': 2.0, 'xy': 0.0, 'y': 0.0, 'x': 0.0}
def q6(x):  # x^T H x = q . [Hxx,Hyy,Hzz,Hxy,Hyz,Hxz]
    return np.stack([x[:,0]**2, x[:,1]**2, x[:,2]**2, 2*x[:,0]*x[:,1], 2*x[:,1]*x[:,2], 2*x[:,0]*x[:,2]], 1)
def sym(c):
    return np.array([[c[0], c[3], c[5]], [c[3], c[1], c[4]], [c[5], c[4], c[2]]])
def neigh(X, p):
    xij = X[p] - X                       # x_ij = x_i - x_j
    r = np.linalg.norm(xij, axis=1)
    m = (r > 0) & (r < H_SUP)
    return np.where(m)[0], xij[m], r[m]
def local(X, p):
    """per-particle data: neighbours, phi_j, M_p, C_p, KGC matrix"""
    j, x, r = neigh(X, p)
    phi = -V*dW(r)/r/(r**2+ETA2)         # >0 ;  Morris pair weight = 2*phi
    M = np.sum(phi*r**4)                 # = -sum V (x.gradW) r^2/(r^2+eta^2)
    q = q6(x)
    A = (phi[:, None, None]*q[:, :, None]*q[:, None, :]).sum(0)
    c = np.linalg.solve(A, np.array([1., 1, 1, 0, 0, 0]))
    gW = (dW(r)/r)[:, None]*x
    Lk = (V*(-x)[:, :, None]*gW[:, None, :]).sum(0)   # sum V (x_j-x_i) (x) gradW_ij
    qc = q @ c
    d = -x; P = np.hstack([d, 0.5*q6(d)]); w = V*W(r)
    G = P.T @ (w[:, None]*P)
    a_mls = (np.linalg.solve(G, P.T*w))[3:6].sum(0)          # L_i = sum_j a_ij (u_j-u_i)
    b = (2*phi*qc)[:, None]*x
    a_fm = 2*phi*qc + V*(L_gw := (gW @ np.linalg.solve(Lk, b.sum(0))))  # Lk symmetric
    wts = {'1': 2*phi*r**2, '2': 2*phi*r**2*3/M, '3a': a_mls, '3b': 2*phi*qc, '3c': a_fm}
    return dict(j=j, x=x, r=r, phi=phi, M=M, c=c, C=sym(c), gW=gW, Lk=Lk, wts=wts, qc=qc)

def candidates(X, p, L, Lall=None):
    """Laplacian of every field at particle p by every candidate.
    Lall: dict particle->local data (needed for symmetric pair averages)"""
    j, x, r, phi = L['j'], L['x'], L['r'], L['phi']
    qc = q6(x) @ L['c']                  # x^T C_i x
    # MLS (weights V W_ij), unknowns g (3), H (6): u_j-u_i = g.d + 1/2 d^T H d, d = x_j - x_i = -x
    d = -x
    P = np.hstack([d, 0.5*q6(d)])        # 0.5*q6 gives 1/2 d^T H d in [Hxx..,Hxy..] coords
    w = V*W(r)
    G = P.T @ (w[:, None]*P)
    out = {}
    for name, f in FIELDS.items():
        u = f(X); du = u[j] - u[p]       # u_j - u_i
        morris = np.sum(2*phi*r**2*du)   # = sum 2V (u_i-u_j) x.gradW/(r^2+eta^2)
        res = {'1 Morris': morris, '2 Morris*3/M_i': morris*3/L['M']}
        coef = np.linalg.solve(G, P.T @ (w*du))
        res['3a MLS quad fit'] = coef[3]+coef[4]+coef[5]
        g_mls = -coef[:3] * 1.0          # gradient estimate (coef = g in d-coordinates)
        g_mls = coef[:3]
        res['3b C_i:Morris (no grad term)'] = np.sum(2*phi*qc*du)
        gk = np.linalg.solve(L['Lk'], (V*du[:, None]*L['gW']).sum(0))   # KGC gradient (exact for linear)
        res['3c FM: C_i:(..-x.grad_KGC)'] = np.sum(2*phi*qc*(du + x@gk))
        res['3d FM with MLS gradient'] = np.sum(2*phi*qc*(du + x@g_mls))
        if Lall is not None:
            fM = np.array([0.5*(3/L['M'] + 3/Lall[jj]['M']) for jj in j])
            res['2s sym (3/M_i+3/M_j)/2'] = np.sum(2*phi*r**2*du*fM)
            qcs = np.array([0.5*(qc[k] + q6(x[k:k+1])[0] @ Lall[jj]['c']) for k, jj in enumerate(j)])
            res['3bs sym (C_i+C_j)/2'] = np.sum(2*phi*qcs*du)
        out[name] = res
    return out

def table(out_list, title):
    names = list(out_list[0]['y2'].keys())
    print(f"\n=== {title} ===")
    print(f"{'candidate':32s} {'y2/2':>17s} {'x2/2':>17s} {'|xy|':>17s} {'|y|':>17s} {'|x|':>17s} {'(y+1)^2/2':>17s}")
    for n in names:
        row = []
        for fld in ['y2', 'x2', 'xy', 'y', 'x', '(y+1)^2']:
            v = np.array([o[fld][n] for o in out_list])
            v = v/2 if fld in ('y2', 'x2', '(y+1)^2') else np.abs(v)
            row.append(f"{v.mean():9.5f}" + (f"±{v.std():7.5f}" if len(v) > 1 else " "*8))
        print(f"{n:32s} " + " ".join(row))

# ---------------- sliding lattice ----------------
svals = np.round(np.arange(0, 1.0, 0.05), 2)
slide = {}
extra = {}
for s in svals:
    X = positions(s)
    L = local(X, i0)
    slide[s] = candidates(X, i0, L)
    ev = np.linalg.eigvalsh(L['C'])
    extra[s] = (len(L['j']), L['M'], ev)
print("sliding lattice: s, #neigh, M_i (continuum 3), eig(C_i) (Morris-normalised: C=3/M*I on aligned)")
for s in svals:
    n, M, ev = extra[s]; print(f"  s={s:4.2f} N={n:2d} M={M:.5f} eigC={ev}")
print("\nMorris sign check (aligned, y^2):", slide[0.0]['y2']['1 Morris'])
for s in [0.0, 0.25, 0.5]:
    table([slide[s]], f"sliding lattice s={s}")
table([slide[s] for s in svals], "sliding lattice, mean ± std over s=0..0.95")
print("\nmax over s of |y2 ratio - 1| and |x2 ratio - 1| (sliding):")
for n in slide[0.0]['y2']:
    ey = max(abs(slide[s]['y2'][n]/2-1) for s in svals)
    ex = max(abs(slide[s]['x2'][n]/2-1) for s in svals)
    sp = max(slide[s]['y2'][n] for s in svals)/min(slide[s]['y2'][n] for s in svals)-1
    print(f"  {n:32s} max|y2-1|={ey:.2e}  max|x2-1|={ex:.2e}  y2 spread(max/min-1)={sp:.2e}")
print("\nper-s y2 ratio:")
for n in slide[0.0]['y2']:
    print(f"  {n:32s}", " ".join(f"{slide[s]['y2'][n]/2:.4f}" for s in svals))

# ---------------- disordered ----------------
rng = np.random.default_rng(12345)
for a in [0.1, 0.25]:
    outs = []; minpair = []; Mrel = []
    for t in range(200):
        X = positions(0.0, a, rng)
        Li = local(X, i0)
        Lall = {jj: local(X, jj) for jj in Li['j']}
        outs.append(candidates(X, i0, Li, Lall))
        minpair.append(min(np.linalg.eigvalsh(Li['C']).min(), min(np.linalg.eigvalsh(Lall[jj]['C']).min() for jj in Li['j'])))
        Mrel.append(Li['M']/3)
    table(outs, f"random a={a} (200 draws, mean ± std)")
    print(f"  M_i/3 mean {np.mean(Mrel):.5f} std {np.std(Mrel):.5f}; min eigenvalue of C over i and neighbours: {np.min(minpair):.4f}")

# ---------- extra diagnostics ----------
def asym(X, Li, Lall, key):
    """sum_j |a_ij - a_ji| / sum_j |a_ij| at particle i0 (0 = pairwise symmetric)"""
    num = 0; den = 0
    for k, jj in enumerate(Li['j']):
        Lj = Lall[jj]; kk = np.where(Lj['j'] == i0)[0][0]
        num += abs(Li['wts'][key][k] - Lj['wts'][key][kk]); den += abs(Li['wts'][key][k])
    return num/den
print("\n--- pair-symmetry defect sum|a_ij-a_ji|/sum|a_ij| and sign of pair coefficients ---")
s_check = {}
for s in [0.25, 0.5]:
    X = positions(s); Li = local(X, i0); Lall = {jj: local(X, jj) for jj in Li['j']}
    o = candidates(X, i0, Li, Lall)
    print(f"sliding s={s}: 2s-2 (y2) = {o['y2']['2s sym (3/M_i+3/M_j)/2']-o['y2']['2 Morris*3/M_i']:.1e}, "
          f"3bs-3b (y2) = {o['y2']['3bs sym (C_i+C_j)/2']-o['y2']['3b C_i:Morris (no grad term)']:.1e}; "
          + ", ".join(f"asym[{k}]={asym(X, Li, Lall, k):.1e}" for k in ['1','2','3a','3b','3c'])
          + f"; min pair coef 3b / Morris = {np.min(Li['qc']/Li['r']**2):.4f}; min MLS weight a_ij = {Li['wts']['3a'].min():.4f}")
rng = np.random.default_rng(7)
for a in [0.1, 0.25]:
    A = {k: [] for k in ['1','2','3a','3b','3c']}; neg = 0; npair = 0; negmls = 0
    for t in range(50):
        X = positions(0.0, a, rng); Li = local(X, i0); Lall = {jj: local(X, jj) for jj in Li['j']}
        for k in A: A[k].append(asym(X, Li, Lall, k))
        neg += np.sum(Li['qc'] < 0); npair += len(Li['qc']); negmls += np.sum(Li['wts']['3a'] < 0)
    print(f"random a={a}: " + ", ".join(f"asym[{k}]={np.mean(A[k]):.3f}" for k in A)
          + f"; pairs with negative 3b coefficient: {neg}/{npair}; negative MLS weights: {negmls}/{npair}")
