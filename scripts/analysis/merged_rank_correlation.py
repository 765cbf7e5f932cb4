#!/usr/bin/env python3
"""The rank correlation (Spearman) of a model-only landscape's J with the SPH J of another landscape
over the same designs and copies (SPH does not depend on the model), and the SPH rank of the model's
best point (maximize). For model-only runs of a changed model against a grid whose SPH values are
already measured (results/design/landscapes.md, thirty-second session).
Usage: scripts/analysis/merged_rank_correlation.py MODEL_LANDSCAPE.csv SPH_LANDSCAPE.csv"""
import csv, sys
def ranks(v):
    idx=sorted(range(len(v)),key=lambda i:v[i]); r=[0]*len(v); i=0
    while i<len(v):
        j=i
        while j+1<len(v) and v[idx[j+1]]==v[idx[i]]: j+=1
        for k in range(i,j+1): r[idx[k]]=(i+j)/2+1
        i=j+1
    return r
def spearman(a,b):
    ra,rb=ranks(a),ranks(b); n=len(a); ma=sum(ra)/n; mb=sum(rb)/n
    num=sum((x-ma)*(y-mb) for x,y in zip(ra,rb)); den=(sum((x-ma)**2 for x in ra)*sum((y-mb)**2 for y in rb))**0.5
    return num/den
if len(sys.argv) != 3:
    sys.exit(__doc__)
model=sys.argv[1]; sph=sys.argv[2]
M={(round(float(r['r1']),6),round(float(r['r2']),6)):r for r in csv.DictReader(open(model)) if r['model_status'].strip('"')=='ok'}
S={(round(float(r['r1']),6),round(float(r['r2']),6)):r for r in csv.DictReader(open(sph)) if r['sph_status'].strip('"')=='ok'}
keys=sorted(set(M)&set(S))
a=[float(M[k]['model_J']) for k in keys]; b=[float(S[k]['sph_J']) for k in keys]
best=max(keys,key=lambda k: float(M[k]['model_J']))
sv=sorted((float(S[k]['sph_J']) for k in keys), reverse=True)
print('points',len(keys),'rank corr %.4f'%spearman(a,b),'model best',best,'SPH rank',sv.index(float(S[best]['sph_J']))+1)
