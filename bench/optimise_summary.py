#!/usr/bin/python3
"""Markdown tables of resos optimise results for bench/README.md, "Optimise (issue 17)".

    /usr/bin/python3 bench/optimise_summary.py bench/results/optimise-NAME.json ...

Per file: every evaluation (shares, RESOS ± standard error, CPM at K = inf with the surrogate's
eigen-densities, RESOS − CPM), the RESOS optimum with its range, CPM's optimum, the time.
"""
import json
import sys


def fmt_shares(members, shares):
    return ", ".join(f"{m['name']} {s:.0f}" if abs(s - round(s)) < 1e-9 else f"{m['name']} {s:.1f}" for m, s in zip(members, shares))


for path in sys.argv[1:]:
    r = json.load(open(path))
    members = r["members"]
    print(f"#### {r['mixture']['name']} (`{path}`)\n")
    print(f"N = {r['inputs']['n']}, R = {r['inputs']['repeat']}, seed {r['inputs']['seed']}, accuracy {r['inputs']['accuracy']}; "
          f"{len(r['evaluations'])} evaluations, stopped: {r['stopped']}; {r['seconds']:.0f} s wall\n")
    print("| # | stage | shares (%) | RESOS ± SE | CPM (K = inf) | RESOS − CPM | time (s) |")
    print("|---|---|---|---|---|---|---|")
    for k, e in enumerate(r["evaluations"], 1):
        se = e["standard_error"]
        print(f"| {k} | {e['stage']} | {fmt_shares(members, e['shares'])} | {e['density']:.4f} ± {se:.4f} | {e['cpm']:.4f} | "
              f"{e['density'] - e['cpm']:+.4f} | {e['seconds']:.0f} |" if se is not None else
              f"| {k} | {e['stage']} | {fmt_shares(members, e['shares'])} | {e['density']:.4f} | {e['cpm']:.4f} | {e['density'] - e['cpm']:+.4f} | {e['seconds']:.0f} |")
    o, s = r["optimum"], r["surrogate"]["optimum"]
    rng = ", ".join(f"{x['member']} {x['lo']:.0f}–{x['hi']:.0f}" for x in o["range"])
    print(f"\nRESOS optimum ({'response surface' if o['from_surface'] else 'best evaluation'}): {fmt_shares(members, o['shares'])}: "
          f"**{o['density']:.4f}** ± {o['standard_error']:.4f} (within one SE: {rng}); CPM there {o['cpm']:.4f}. "
          f"CPM optimum: {fmt_shares(members, s['shares'])}: {s['density']:.4f}; surrogate scan {r['surrogate']['seconds']:.2f} s.\n")
