# Issue 16 item 6 (docs/quiet_rest.md, eighth session): Morris Laplacian of y^2 on a cubic lattice
# whose layer k is shifted by k*s along x (cubic spline, h = 2 spacing). python3 offset_laplacian.py
import numpy as np
D=1.0; h=2.0*D; hs=h/2; sigma=1/(np.pi*hs**3); V=D**3; eta2=0.01*h**2
def f(q):  return np.where(q<1,1-1.5*q**2+0.75*q**3,np.where(q<2,0.25*(2-q)**3,0.0))
def fp(q): return np.where(q<1,-3*q+2.25*q**2,np.where(q<2,-0.75*(2-q)**2,0.0))
W =lambda r: sigma*f(r/hs)
dW=lambda r: sigma*fp(r/hs)/hs
def neigh(shift):            # shift(k) = x-displacement of layer k; particle i at origin
    pts=[]
    for k in range(-3,4):
        for ix in range(-5,6):
            for iz in range(-3,4):
                x=ix+shift(k); x-=np.round(x) if False else 0
                pts.append((x,k,iz))
    P=np.array(pts,float); r=np.linalg.norm(P,axis=1)
    return P,r
def quantities(shift):
    P,r=neigh(shift); xij=-P; m=r>1e-12
    rho=V*np.sum(W(r))                       # includes self
    xm,rm=xij[m],r[m]; yj=P[m,1]
    F=rm*dW(rm)/(rm**2+eta2)                 # x_ij.gradW/(r^2+eta^2)
    Lyy=np.sum(2*V*(0-yj**2)*F)              # u=y^2, exact 2
    Ly =np.sum(2*V*(0-yj)*F)                 # u=y,   exact 0
    gW=V*np.sum((dW(rm)/rm)[:,None]*xm,axis=0)
    return Lyy/2.0,Ly,gW[1],rho
S=np.round(np.arange(0,1.0001,0.05),2)
for name,sh in [("symmetric: layer k shifted by k*s",lambda s:(lambda k:k*s)),
                ("only layer +1 shifted by s (others fixed)",lambda s:(lambda k:s if k==1 else 0.0))]:
    print("\n"+name); print(" s     L(y^2)/2   L(y)        gradW_y     rho_sum")
    rows=[]
    for s in S:
        q=quantities(sh(s)); rows.append(q)
        print(f"{s:4.2f}  {q[0]:.5f}   {q[1]:+.2e}  {q[2]:+.2e}  {q[3]:.5f}")
    rows=np.array(rows[:-1])                 # s in [0,1)
    # finer mean
    fine=np.array([quantities(sh(s)) for s in np.arange(0,1,0.005)])
    print("mean over s in [0,1) (step .05):",np.round(rows.mean(0),5))
    print("mean over s in [0,1) (step .005):",np.round(fine.mean(0),5))
    print("min/max ratio:",fine[:,0].min(),fine[:,0].max())
