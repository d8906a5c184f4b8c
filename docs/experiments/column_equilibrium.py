"""Per-layer stiffness that would hold a resting cubic-lattice column (periodic in x and z, Delta = 1,
g = 1) on a floor of lattice wall samples, with the Akinci wall term k_i V_k grad W_ik (the crate's and
SPlisHSPlasH's): solves the N force balances for the N layer stiffnesses and prints them beside the
hydrostatic k. The answer alternates in sign (even layers ~ +2x hydrostatic, odd layers negative),
because on the lattice a wall-adjacent particle's own k exerts no force on it (sum_j V grad W_ij +
sum_k V_k grad W_ik = 0), so only k of the layer above (which pushes it down) acts on it: with k >= 0
the lattice column is not an equilibrium. Run: python3 docs/experiments/column_equilibrium.py 10
(see docs/quiet_rest.md, third session).
"""
# 1D hydrostatic column of a cubic lattice (periodic in x,z), floor of lattice wall layers, m=1 wall term.
# Solve for per-layer kappa so every layer is in equilibrium; compare with hydrostatic.
import math, sys
h=2.0; sig=8/(math.pi*h**3); gs=48/(math.pi*h**3)
def W(r):
    q=r/h
    if q>1: return 0.0
    if q<=0.5: return sig*(6*q**3-6*q**2+1)
    return sig*2*(1-q)**3
def gr(r):
    q=r/h
    if r<1e-9 or q>1: return 0.0
    if q<=0.5: return gs/h*q*(3*q-2)/r
    return -gs/h*(1-q)**2/r
offs=[(x,y,z) for x in range(-2,3) for y in range(-2,3) for z in range(-2,3) if 0<math.sqrt(x*x+y*y+z*z)<h]
# per layer difference d=y_j-y_i: sum over in-plane offsets of (y_i-y_j)*g(r) -> vertical grad component sum
G={}; Wd={}
for (x,y,z) in offs:
    r=math.sqrt(x*x+y*y+z*z)
    G[y]=G.get(y,0)+(-y)*gr(r)
    Wd[y]=Wd.get(y,0)+W(r)
Wd[0]+=W(0)
lat=sum(Wd.values()); Vw=1/lat
N=int(sys.argv[1]) if len(sys.argv)>1 else 10
g=9.81e0  # in units Delta=1: use dimensionless g*Delta -> kappa in units g*Delta
g=1.0
# unknown kappa_i; equation: a_i = -sum_j V (k_i+k_j) G[yj-yi] - k_i sum_wall Vw G - g = 0  (vertical; G[d] is grad sum (y_i-y_j)g)
import itertools
A=[[0.0]*N for _ in range(N)]; b=[g]*N  # -(...)=g -> sum ... = -g
for i in range(N):
    row=A[i]
    for d in (-1,1):
        j=i+d
        if 0<=j<N:
            row[i]+=G[d]; row[j]+=G[d]
    # wall layers at index -1,-2
    for w in (-1,-2):
        d=w-i
        if d in G: row[i]+=Vw*G[d]
    b[i]=-g
# solve
import copy
M=[A[i][:]+[b[i]] for i in range(N)]
for c in range(N):
    p=max(range(c,N),key=lambda r:abs(M[r][c])); M[c],M[p]=M[p],M[c]
    if abs(M[c][c])<1e-12: print('singular at',c); sys.exit()
    for r in range(N):
        if r!=c:
            f=M[r][c]/M[c][c]
            for k in range(c,N+1): M[r][k]-=f*M[c][k]
k=[M[i][N]/M[i][i] for i in range(N)]
c_lat=-sum(G[d]*d for d in G)  # moment
print('lattice moment c=%.4f, wall V=%.6f'%( -sum(G[d]*(-d) for d in G)/1, Vw))
for i in range(N):
    hyd=(N-i-0.5)  # depth of layer centre below surface at N (units Delta, g=1)
    print(i, 'kappa %.4f'%k[i], 'hydrostatic/c %.4f'%(hyd/1.02), 'density rho/rho0 %.5f'%(sum(Wd[d] for d in Wd if 0<=i+d<N)+sum(Vw*Wd[w-i] for w in (-1,-2) if (w-i) in Wd)))
