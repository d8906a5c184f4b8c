import math, random
h=2.0
def F(r):
    q=r/h; gs=48/(math.pi*h**3)
    if q<=0.5: return gs/h*q*(3*q-2)/r
    if q<1: t=1-q; return -gs/h*t*t/r
    return 0
def dot(a,b): return sum(x*y for x,y in zip(a,b))
def moments(pts):
    eta2=0.01*h*h; m=c=m45=c45=0
    e=(1/2**.5,1/2**.5,0); n=(1/2**.5,-1/2**.5,0)
    for s in pts:
        r=math.sqrt(dot(s,s))
        if r==0 or r>=h: continue
        f=F(r)
        m += -2*f*s[1]**2*r*r/(r*r+eta2)
        c += -10*f*s[0]**2*s[1]**2/(r*r+eta2)
        se=dot(s,e); sn=dot(s,n)
        c45 += -10*f*se**2*sn**2/(r*r+eta2)
        m45 += -2*f*sn**2*r*r/(r*r+eta2)
    return [round(x,4) for x in (m,c,m45,c45)]
R=range(-3,4)
lat=[(i,j,k) for i in R for j in R for k in R]
print("lattice morris, central, morris45, central45:", moments(lat))
for dx in [0.25,0.5]:
    pts=[(i+dx*j,j,k) for i in range(-5,6) for j in R for k in R]
    print("sheared",dx, moments(pts))
def rot():
    # random rotation via quaternion
    a,b,c,d=[random.gauss(0,1) for _ in range(4)]; nrm=math.sqrt(a*a+b*b+c*c+d*d); a,b,c,d=[x/nrm for x in (a,b,c,d)]
    return [[a*a+b*b-c*c-d*d,2*(b*c-a*d),2*(b*d+a*c)],[2*(b*c+a*d),a*a-b*b+c*c-d*d,2*(c*d-a*b)],[2*(b*d-a*c),2*(c*d+a*b),a*a-b*b-c*c+d*d]]
random.seed(1); acc=[0]*4; N=300
for t in range(N):
    q=rot(); pts=[tuple(dot(row,p) for row in q) for p in lat]
    acc=[x+y for x,y in zip(acc,moments(pts))]
print("rotated avg",[round(x/N,4) for x in acc])
