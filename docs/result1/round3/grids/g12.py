import sys, json; from pathlib import Path; sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'scripts')); sys.path.insert(0, str(Path(__file__).resolve().parent))
from result1_round3 import grid
rows=[json.loads(l) for l in open(str(Path(__file__).resolve().parents[1] / 'g10.jsonl'))]
vs=[(r['label']+' [seeds 10-19]', r['changes']) for r in rows if r['label'] in ('A-x0=12', 'A: siren+cars first, w2.75 v1.5 lm0.5 s(5,2.3) x0=14 x1=65 T20 top14/8.5')]
grid(vs, list(range(10,20)), sys.argv[1])
