import math, random
D=1.0; h=2.0
def W(r):
    q=r/h; s=8/(math.pi*h**3)
    if q<=0.5: return s*(6*q*q*(q-1)+1)
    if q<1: return s*2*(1-q)**3
    return 0
def F(r):
    q=r/h; gs=48/(math.pi*h**3)
    if r==0: return 0
    if q<=0.5: return gs/h*q*(3*q-2)/r
    if q<1: t=1-q; return -gs/h*t*t/r
    return 0
eta2=0.01*h*h
def coef(r): return -2*F(r)*r*r/(r*r+eta2)
# lattice wall volume V = 1/sum W over lattice
R=range(-3,4)
Vl=1/sum(W(math.sqrt(i*i+j*j+k*k)) for i in R for j in R for k in R)
print("lattice volume", Vl)
def ghost(d, layers=2):
    s=0; dens=0
    for l in range(layers):
        depth=(l+0.5)*D
        for i in range(-3,4):
            for k in range(-3,4):
                x=i*D; z=k*D; y=d+depth
                r=math.sqrt(x*x+y*y+z*z)
                beta=min(1+depth/max(d,0.25),2)
                s+=Vl*coef(r)*beta; dens+=Vl*W(r)
    return s,dens
def fullghost(d):
    # continuum ghost half-space with mirror beta unlimited
    s=0; n=60; L=2.0
    for a in range(n):
      for b in range(n):
        for c in range(n):
          x=-L+(a+.5)*2*L/n; z=-L+(c+.5)*2*L/n; depth=(b+.5)*L/n
          y=d+depth; r=math.sqrt(x*x+y*y+z*z)
          s+=coef(r)*(1+depth/d)*(2*L/n)**2*(L/n)
    return s
# single surface layer with spacing a (square grid, like poisson ~0.48*D radius => spacing ~0.5D?), Akinci volume
def layer(d, a):
    m=int(3/a)+1
    Vk=1/sum(W(a*math.sqrt(i*i+k*k)) for i in range(-m,m+1) for k in range(-m,m+1))
    s=0; dens=0
    for i in range(-m,m+1):
        for k in range(-m,m+1):
            r=math.sqrt((i*a)**2+(k*a)**2+d*d)
            s+=Vk*coef(r); dens+=Vk*W(r)
    return s,dens,Vk
for d in [0.5,1.0,1.5]:
    g,gd=ghost(d); fg=fullghost(d)
    for a in [0.5,0.7]:
        l,ld,Vk=layer(d,a)
        print(f"d={d}: lattice-wall(2 layers, beta) {g:.4f} dens {gd:.4f}; continuum ghost {fg:.4f}; layer a={a}: {l:.4f} dens {ld:.4f} Vk={Vk:.4f} -> ratio ghost/layer {fg/l:.3f}")
