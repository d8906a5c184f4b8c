"""Vertical pressure force -sum_j V (k_i + k_j) grad W_ij on a particle of an infinite cubic
lattice (spacing 1, cubic spline with support h = 2, V = 1) for a few stiffness fields k(layer).
It shows that the force on a layer depends only on k in the layers next to it: the even and odd
layers' pressures act on each other's particles only, and an alternating k exerts no force.
Run: python3 docs/experiments/sublattice_forces.py (see docs/quiet_rest.md, cause 8)."""
import math, itertools
h=2.0; dx=1.0
gs=48/(math.pi*h**3)
def g(r):  # W'(r)/r
    q=r/h
    if r<1e-9 or q>1: return 0.0
    if q<=0.5: return gs/h*q*(3*q-2)/r
    return -gs/h*(1-q)**2/r
V=1.0
offs=[(x,y,z) for x in range(-2,3) for y in range(-2,3) for z in range(-2,3) if 0<math.sqrt(x*x+y*y+z*z)<h]
def force(kappa, y):  # vertical force -sum V (k_i+k_j) dW on particle in layer y (infinite lattice in x,z), kappa(layer)
    f=0
    for (x,yy,z) in offs:
        d=(-x,-yy,-z)  # x_i - x_j with j at offset
        r=math.sqrt(x*x+yy*yy+z*z)
        f+= -V*(kappa(y)+kappa(y+yy))*d[1]*g(r)
    return f
lin=lambda y: -y
even_only=lambda y: -y if y%2==0 else 0.0
odd_only=lambda y: -y if y%2!=0 else 0.0
alt=lambda y: (-1)**y
for name,k in [('linear',lin),('linear on even layers only',even_only),('linear on odd only',odd_only),('alternating',alt)]:
    print(name, [round(force(k,y),4) for y in range(4,8)])
