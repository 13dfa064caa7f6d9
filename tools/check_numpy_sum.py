# Checks that numpy sums float64 arrays in the pairwise order that
# src/env/numpy.rs reproduces (8 accumulators up to 128 elements, halving
# beyond). Prints "bad 0" when every random case agrees bit for bit.
import numpy as np
def pw(a):
    n=len(a)
    if n<8:
        r=0.0
        for x in a: r+=x
        return r
    if n<=128:
        r=list(a[:8]); i=8
        while i < n-(n%8):
            for j in range(8): r[j]+=a[i+j]
            i+=8
        res=((r[0]+r[1])+(r[2]+r[3]))+((r[4]+r[5])+(r[6]+r[7]))
        while i<n: res+=a[i]; i+=1
        return res
    n2=n//2; n2-=n2%8
    return pw(a[:n2])+pw(a[n2:])
rng=np.random.default_rng(0)
bad=0
for n in [1,2,3,6,7,8,9,17,84,100,200,1000]:
    for t in range(2000):
        a=rng.standard_normal(n)*rng.uniform(0,1e3)
        a=np.square(a)
        if float(np.sum(a))!=0.0+pw([float(x) for x in a]): bad+=1; print("mismatch",n); break
    b=np.square(rng.standard_normal((14,6)))
    if float(np.sum(b))!=pw([float(x) for x in b.ravel()]): print("2d mismatch")
print("bad",bad)
