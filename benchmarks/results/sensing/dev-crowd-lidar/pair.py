import csv,sys
rows=sys.argv[2:]; base=sys.argv[1]
def load(r): return {int(t['seed']):t['interference_free']=='true' for t in csv.DictReader(open(f'{r}/trials.csv'))}
b=load(base)
for r in rows:
    x=load(r); s=sorted(set(b)&set(x))
    only_r=[k for k in s if x[k] and not b[k]]; only_b=[k for k in s if b[k] and not x[k]]
    print(f"{r:10s} {sum(x[k] for k in s)/len(s):.2f} vs {base} {sum(b[k] for k in s)/len(s):.2f}: only {r} {len(only_r)} {only_r}, only {base} {len(only_b)} {only_b}")
