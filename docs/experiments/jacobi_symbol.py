# Fourier symbol of the DFSPH density-solve operator on the cubic lattice (spacing 1, h = 2),
# relative to its Jacobi diagonal: lambda(k) = |s(k)|^2 / sum_j |V g d_j|^2,
# s(k) = sum_j V g(r_j) d_j sin(k . d_j). Jacobi with relaxation w is stable iff w*lambda < 2.
import numpy as np, itertools
h=2.0
def g(r):
    q=r/h; sigma=8/(np.pi*h**3)
    if q<=0.5: dw=sigma*(18*q*q-12*q)/h   # d/dr of 6q^3-6q^2+1 -> (18q^2-12q)/h
    elif q<=1: dw=sigma*(-6*(1-q)**2)/h
    else: return 0.0
    return dw/r
offs=[np.array(d,float) for d in itertools.product(range(-2,3),repeat=3) if 0<np.linalg.norm(d)<h]
diag=sum((g(np.linalg.norm(d))**2)*d.dot(d) for d in offs)
best=(0,None)
lams=[]
n=24
for a in range(n+1):
  for b in range(a+1):
    for c in range(b+1):
      k=np.pi*np.array([a,b,c])/n
      s=sum(g(np.linalg.norm(d))*d*np.sin(k.dot(d)) for d in offs)
      lam=s.dot(s)/diag
      lams.append(lam)
      if lam>best[0]: best=(lam,k/np.pi)
print("max lambda", best[0], "at k/pi", best[1])
for kk in [(0.5,0,0),(0.5,0.5,0),(0.5,0.5,0.5),(0.3,0,0),(0.6,0.6,0)]:
    k=np.pi*np.array(kk); s=sum(g(np.linalg.norm(d))*d*np.sin(k.dot(d)) for d in offs); print(kk, s.dot(s)/diag)

# A step's iterations in sequence with relaxations w1, w2, ...: each mode is multiplied by
# the product of (1 - w*lambda); the largest amplification over all modes (k = 0 gives 1).
lams=np.array(lams)
for seq in [(1,1),(0.5,0.5),(1,0.5),(0.75,0.75),(1,1,1),(1,0.5,1)]:
    amp=np.ones_like(lams)
    for w in seq: amp*=(1-w*lams)
    print(seq, "largest |amplification| %.3f" % np.abs(amp).max(),
          "; on the band lambda > 2: %.3f" % np.abs(amp[lams>2]).max())
