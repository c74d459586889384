import json, glob, collections
for m in ('corner','doorway'):
    kinds=collections.Counter(); n=0; lim=collections.defaultdict(list); slow=collections.Counter()
    for f in sorted(glob.glob(f'/tmp/psdiag/{m}-*/decisions.jsonl')):
        for l in open(f):
            d=json.loads(l); n+=1
            ps=d['decision'].get('passive_safety')
            if not ps: continue
            k=(ps.get('occluder') or {}).get('kind','none')
            cmd=d['decision']['command'][0]
            binding = abs(cmd) >= ps['limit_mps']-0.2-1e-9  # the chosen speed within a grid step of the limit
            kinds[k]+=1; lim[k].append(ps['limit_mps'])
            if ps['limit_mps'] < 1.2 and binding: slow[k]+=1
    print(m, 'decisions', n, {k:(v, round(sum(lim[k])/len(lim[k]),2), slow[k]) for k,v in kinds.items()})
