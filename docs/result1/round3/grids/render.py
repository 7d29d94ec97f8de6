"""Render every Round 3 variant (docs/result1/round3/*.jsonl) as one markdown table."""
import json, glob, os
H = [("highway","car_0 leaves its lane","c0 lane"),("highway","car_1 leaves the road","c1 road"),("highway","ambulance ends ahead of car_0","ahead"),("highway","no collision","no col"),("highway","nobody beyond the hard limit","limit")]
C = [("city","nobody leaves the road","on road"),("city","car_0 stays in its lane","c0 in"),("city","car_0 moves towards its edge","c0 edge"),("city","ambulance crosses the centre line","cross"),("city","car_1 moves towards the centre","c1 centre"),("city","ambulance passes car_0","passes"),("city","no collision","no col")]
out = ["# Round 3: every variant and its rates", "",
       "Generated from the JSON lines in this folder (`scripts/result1_round3.py`, `scripts/result1_search.py`).",
       "Each cell: variations where the criterion holds / variations; `!` = fails on seed 0 unperturbed.", ""]
for f in sorted(glob.glob(str(__import__('pathlib').Path(__file__).resolve().parents[1]) + '/*.jsonl')):
    rows = [json.loads(l) for l in open(f)]
    n = next(r[s]['n'] for r in rows for s in ('highway', 'city') if s in r)
    out += [f"## {os.path.basename(f)} ({len(rows)} variants, {n} variations each)", "",
            "| variant | " + " | ".join("H " + c[2] for c in H) + " | " + " | ".join("C " + c[2] for c in C) + " |",
            "|---|" + "---|" * (len(H) + len(C))]
    for r in rows:
        cells = []
        for s, k, _ in H + C:
            cells.append(f"{r[s]['rates'][k]}{'' if r[s]['nominal'][k] else '!'}" if s in r else "-")
        out.append(f"| {r['label'].replace('|','/')} | " + " | ".join(cells) + " |")
    out.append("")
open(str(__import__('pathlib').Path(__file__).resolve().parents[1]) + '/variants.md','w').write("\n".join(out))
print(len(out))
