"""Geometric stiffness of a pressurised lattice on the density-constraint manifold.

The DFSPH pressure force -sum_j V (k_i + k_j) grad W_ij (with the wall term k_i V_k grad W_ik) is the
constraint force of the density constraints rho_i <= rho0 with multipliers k_i. Under a uniform k the
motions that keep every rho_i fixed to first order (u orthogonal to d(k) = sum_j V grad W(x_j) sin(k.x_j))
feel only the curvature term k * sum_j V Hess W(x_j) (1 - cos k.x_j). A negative value means the
lattice is not a stable equilibrium under pressure: the mode grows at sqrt(|K| k)/Delta.

Prints the most negative constrained stiffness over the Brillouin zone (units k V / Delta^2, Delta the
number-density spacing n^(-1/3)) for the simple cubic and the face-centred cubic lattice, each at the
number density 1/Delta^3 and rescaled so that sum V W = 1. Support from the environment: H=2.0 (the
crate's h = 2 Delta), e.g. `H=2.15 python3 docs/experiments/lattice_stability.py 16`. The argument is the
number of k samples per axis (8 takes a second). See docs/quiet_rest.md, third session.
"""
import math, sys
import os
h=float(os.environ.get("H","2.0"))
sig=8/(math.pi*h**3); gs=48/(math.pi*h**3)
def W(r):
    q=r/h
    if q>1: return 0.0
    if q<=0.5: return sig*(6*q**3-6*q**2+1)
    return sig*2*(1-q)**3
def dW(r):
    q=r/h
    if q>1: return 0.0
    if q<=0.5: return gs/h*q*(3*q-2)
    return -gs/h*(1-q)**2
def d2W(r):
    q=r/h
    if q>1: return 0.0
    if q<=0.5: return gs/h/h*(6*q-2)
    return gs/h/h*2*(1-q)
def lattice(kind, a):
    pts=[]; R=int(h/a)+3
    base={'sc':[(0,0,0)],'fcc':[(0,0,0),(.5,.5,0),(.5,0,.5),(0,.5,.5)],'bcc':[(0,0,0),(.5,.5,.5)]}[kind]
    for i in range(-R,R+1):
        for j in range(-R,R+1):
            for k in range(-R,R+1):
                for b in base:
                    p=((i+b[0])*a,(j+b[1])*a,(k+b[2])*a)
                    r=math.sqrt(sum(c*c for c in p))
                    if 1e-9<r<h: pts.append((p,r))
    return pts
def eig3(M):
    # symmetric 3x3 eigenvalues (Smith's method)
    p1=M[0][1]**2+M[0][2]**2+M[1][2]**2
    q=(M[0][0]+M[1][1]+M[2][2])/3
    if p1<1e-14: return sorted([M[0][0],M[1][1],M[2][2]])
    p2=sum((M[i][i]-q)**2 for i in range(3))+2*p1
    p=math.sqrt(p2/6)
    B=[[(M[i][j]-(q if i==j else 0))/p for j in range(3)] for i in range(3)]
    detB=(B[0][0]*(B[1][1]*B[2][2]-B[1][2]*B[2][1])-B[0][1]*(B[1][0]*B[2][2]-B[1][2]*B[2][0])+B[0][2]*(B[1][0]*B[2][1]-B[1][1]*B[2][0]))
    r=max(-1,min(1,detB/2)); phi=math.acos(r)/3
    e1=q+2*p*math.cos(phi); e3=q+2*p*math.cos(phi+2*math.pi/3); e2=3*q-e1-e3
    return sorted([e1,e2,e3])
def analyse(kind, nb, scale_to_one):
    a=nb**(1/3)
    pts=lattice(kind,a)
    V=1.0
    s=V*(W(0)+sum(W(r) for p,r in pts))
    if scale_to_one:
        # find a so that sum V W = 1 with V=1
        lo,hi=a*0.9,a*1.1
        for _ in range(60):
            m=(lo+hi)/2
            pts=lattice(kind,m); s=W(0)+sum(W(r) for p,r in pts)
            if s>1: lo=m
            else: hi=m
        a=(lo+hi)/2; pts=lattice(kind,a); s=W(0)+sum(W(r) for p,r in pts)
    Hs=[]
    for p,r in pts:
        e=[c/r for c in p]; A=d2W(r); B=dW(r)/r
        Hs.append((p,[[A*e[i]*e[j]+B*((i==j)-e[i]*e[j]) for j in range(3)] for i in range(3)], [dW(r)*c for c in e]))
    N=int(sys.argv[1]) if len(sys.argv)>1 else 12
    kmax=4*math.pi/a
    worst=(1e9,None); longi=1e9
    for ix in range(N+1):
        for iy in range(N+1):
            for iz in range(N+1):
                k=(ix*kmax/N,iy*kmax/N,iz*kmax/N)
                K=[[0.0]*3 for _ in range(3)]; d=[0.0]*3
                for p,Hm,g in Hs:
                    ph=sum(k[t]*p[t] for t in range(3))
                    c=1-math.cos(ph); sn=math.sin(ph)
                    for i in range(3):
                        d[i]+=g[i]*sn
                        for j in range(3): K[i][j]+=2*Hm[i][j]*c
                dn=math.sqrt(sum(x*x for x in d))
                if dn>1e-6:
                    n=[x/dn for x in d]
                    P=[[(i==j)-n[i]*n[j] for j in range(3)] for i in range(3)]
                    PK=[[sum(P[i][a_]*K[a_][b]*P[b][j] for a_ in range(3) for b in range(3)) for j in range(3)] for i in range(3)]
                    ev=eig3(PK)
                    # one eigenvalue ~0 belongs to n; take min over the two others
                    evs=sorted(ev, key=lambda x: abs(x))[1:]
                    m=min(evs)
                else:
                    m=eig3(K)[0]
                if m<worst[0]: worst=(m,tuple(round(x/math.pi*a,3) for x in k), dn)
    print(kind, 'a=%.4f'%a, 'sum VW=%.6f'%s, 'min constrained stiffness (units kappa V/D^2) %.4f'%worst[0], 'at k*a/pi', worst[1], '|d|=%.3g'%worst[2])
for kind,nb in [("sc",1),("fcc",4)]:
    analyse(kind,nb,False)
    analyse(kind,nb,True)
