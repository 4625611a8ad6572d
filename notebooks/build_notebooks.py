"""Writes the notebooks of this folder from their cell sources (run it after editing; outputs stay empty).

    python notebooks/build_notebooks.py
"""

from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).parent
QUICK = ("import os\n"
         "QUICK = os.environ.get('WAVETOL_QUICK') == '1'  # the test suite runs the notebooks quickly\n"
         "import numpy as np\nimport matplotlib.pyplot as plt\n")

NOTEBOOKS = {
    "01_seed_paper_fig3.ipynb": [
        new_markdown_cell("# 1. The seed paper's Fig. 3 for Table 1\n\n"
                          "Vibration amplitude and frequency against the waviness order of the outer race, radial and "
                          "axial, from the full nonlinear model (0.05 um per order, 5000 rpm). The seed paper's rules: "
                          "radial vibration for k = lZ +/- 1 and axial for k = lZ, at l Z f_c (Z = 8)."),
        new_code_cell(QUICK + "import surrogate\n"
                      "system = surrogate.default_system()\n"
                      "orders = range(1, 26 if QUICK else 41)\n"
                      "runs = surrogate.grid_runs(orders, [0.05e-6], [5000 * surrogate.RPM])\n"
                      "sim = surrogate.simulate(system, runs)\n"
                      "radial = np.array([r.radial_rms * 1e6 for r in sim.results])\n"
                      "axial = np.array([r.axial_rms * 1e6 for r in sim.results])\n"
                      "print(sim.frequencies, sim.natural_frequencies())"),
        new_code_cell("z = system.bearing.ball_count\n"
                      "k = np.array(list(orders))\n"
                      "FLOOR = 1e-8  # [um] RMS below this (orders that excite nothing at first order) is drawn at the floor\n"
                      "fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True, layout='constrained')\n"
                      "a1.bar(k - 0.2, np.maximum(radial, FLOOR), 0.4, label='radial RMS')\n"
                      "a1.bar(k + 0.2, np.maximum(axial, FLOOR), 0.4, label='axial RMS')\n"
                      "below = int(np.sum(radial < FLOOR) + np.sum(axial < FLOOR))\n"
                      "a1.set_yscale('log'); a1.set_ylim(FLOOR / 2, 1); a1.set_ylabel('RMS [um]')\n"
                      "for l in range(1, k.max() // z + 2):\n"
                      "    for kk, c in ((l * z - 1, 'C0'), (l * z, 'C1'), (l * z + 1, 'C0')):\n"
                      "        if kk <= k.max(): a1.axvline(kk, color=c, ls=':', lw=0.8)\n"
                      "a1.legend(title=f'{below} bars below {FLOOR:g} um drawn at the floor', loc='upper left',\n"
                      "          bbox_to_anchor=(1.01, 1.0), fontsize=8, title_fontsize=8)\n"
                      "top = [max(r.lines, key=lambda ln: max(ln.radial, ln.axial)).frequency if r.lines else np.nan\n"
                      "       for r in sim.results]\n"
                      "a2.plot(k, top, 'o'); a2.set_ylabel('strongest line [Hz]'); a2.set_xlabel('waviness order k [UPR]')\n"
                      "for l in range(1, 6):\n"
                      "    f = l * sim.frequencies.bpfo\n"
                      "    a2.axhline(f, color='0.7', lw=0.6)\n"
                      "    a2.annotate(f'l = {l}: {f:.0f} Hz', (1.01, f), xycoords=('axes fraction', 'data'), fontsize=8,\n"
                      "                va='center')\n"
                      "fig.suptitle('Seed paper Fig. 3, Table 1 bearing: every order alone at 0.05 um, 5000 rpm\\n'\n"
                      "             '(dotted: k = lZ +/- 1 radial, k = lZ axial; grey lines: l Z f_c)', fontsize=10)\n"
                      "plt.show()"),
        new_code_cell("severe_r = [kk for kk in k if kk % z in (1, z - 1) and kk > 1]\n"
                      "severe_a = [kk for kk in k if kk % z == 0]\n"
                      "other = [kk for kk in k if kk not in severe_r + severe_a]\n"
                      "print('weakest severe radial / strongest other radial:',\n"
                      "      min(radial[np.array(severe_r) - 1]) / max(radial[np.array(other) - 1]))\n"
                      "print('weakest severe axial  / strongest other axial :',\n"
                      "      min(axial[np.array(severe_a) - 1]) / max(axial[np.array(other) - 1]))"),
        new_markdown_cell("The ratios are large for the l = 1, 2 severe orders; higher l lines are far above both "
                          "natural frequencies (mass-controlled) and approach the Hertz second-order line of k = Z/2 "
                          "axially. The paper's 'most severe when BPF matches a natural frequency' is the resonance "
                          "at 3658 rpm: try `speeds = [3658 * RPM]` above."),
        new_markdown_cell("## The other parts: inner race and balls\n\n"
                          "The same rules for the other wavy parts (docs/model.md sections 4.5 and 4.6): inner-race "
                          "order k = lZ + 1 whirls forward at l Z f_i + f_s, k = lZ - 1 backward at l Z f_i - f_s, "
                          "k = lZ is axial at l Z f_i; a ball's even order k = 2l gives an axial line at k f_b and "
                          "radial lines at k f_b +/- f_c, its odd orders cancel between the ball's two contacts. "
                          "Both are shot as orbits that close turned about the shaft axis, so each run takes "
                          "milliseconds and its lines are exact."),
        new_code_cell("inner = surrogate.simulate(system, surrogate.grid_runs(orders, [0.05e-6], [5000 * surrogate.RPM],\n"
                      "                                                      race='inner'))\n"
                      "ball_orders = range(1, 9 if QUICK else 13)\n"
                      "balls = surrogate.simulate(system, surrogate.grid_runs(ball_orders, [0.05e-6], [5000 * surrogate.RPM],\n"
                      "                                                      race='ball', seed=1))\n"
                      "f = inner.frequencies\n"
                      "fi = f.shaft - f.cage\n"
                      "fig, axes = plt.subplots(1, 2, figsize=(12, 4), layout='constrained')\n"
                      "for ax, sim_, ks, title in ((axes[0], inner, k, 'inner race'),\n"
                      "                            (axes[1], balls, np.array(list(ball_orders)), 'balls (random phases)')):\n"
                      "    rad = np.array([r.radial_rms * 1e6 for r in sim_.results])\n"
                      "    ax_ = np.array([r.axial_rms * 1e6 for r in sim_.results])\n"
                      "    ax.bar(ks - 0.2, np.maximum(rad, FLOOR), 0.4, label='radial RMS')\n"
                      "    ax.bar(ks + 0.2, np.maximum(ax_, FLOOR), 0.4, label='axial RMS')\n"
                      "    ax.set_yscale('log'); ax.set_ylim(FLOOR / 2, 1); ax.set_xlabel('waviness order k [UPR]')\n"
                      "    ax.set_ylabel('RMS [um]'); ax.set_title(f'{title}, 0.05 um, 5000 rpm'); ax.legend(fontsize=8)\n"
                      "plt.show()\n"
                      "for r in inner.results[6:9]:\n"
                      "    top = max(r.lines, key=lambda ln: max(ln.radial, ln.axial))\n"
                      "    print(f'inner k = {r.run.waviness.orders[0]}: strongest line {top.frequency:.2f} Hz '\n"
                      "          f'(8 f_i - f_s = {8 * fi - f.shaft:.2f}, 8 f_i = {8 * fi:.2f}, 8 f_i + f_s = {8 * fi + f.shaft:.2f})')\n"
                      "two = balls.results[1]\n"
                      "print('ball k = 2 lines [Hz]:', sorted(round(ln.frequency, 2) for ln in two.lines\n"
                      "                                     if max(ln.radial, ln.axial) > 0.05 * two.radial_rms),\n"
                      "      f'(2 f_b - f_c = {2 * f.ball_spin - f.cage:.2f}, 2 f_b = {2 * f.ball_spin:.2f}, '\n"
                      "      f'2 f_b + f_c = {2 * f.ball_spin + f.cage:.2f})')"),
    ],
    "02_allocation_walkthrough.ipynb": [
        new_markdown_cell("# 2. Allocation walkthrough\n\nLimits and coupling, the order-resolved spec, its gain over "
                          "a single cap (the conventional, roundness-only spec) and its verification by simulation."),
        new_code_cell(QUICK + "import allocator\nimport surrogate\n"
                      "settings = allocator.Settings()\n"
                      "print(settings.limits)\nprint(settings.coupling)\n"
                      "a = allocator.allocate(settings=settings)\n"
                      "spec = a.spec\n"
                      "print(allocator.spec_table(spec))"),
        new_code_cell("a.plot_amplitudes(); plt.show()\n"
                      "a.plot_campbell(); plt.show()\n"
                      "print('forbidden orders:', spec.part('outer').forbidden_order_numbers)\n"
                      "print('cost ratio uniform / allocated:', round(spec.gain.cost_ratio_uniform_over_allocated, 2))"),
        new_code_cell("res = allocator.verify(spec, samples=2 if QUICK else 20, adversarial=not QUICK)  # (quick: no search)\n"
                      "print('passed:', res.passed)\n"
                      "for k, w in res.worst.items(): print(k, round(w['value_um'], 5), '<=', w['limit_um'])"),
        new_markdown_cell("## The whole bearing\n\nThe outer race, the inner race and the balls under the same "
                          "limits and bands (`limits.parts`, `wavetol allocate --parts outer,inner,ball`). Contact "
                          "is one requirement for the bearing: the races' amplitudes and twice the balls' even "
                          "orders share the approach of one ball, and that holds most orders here. A ball's odd "
                          "orders change no diameter and take the ball's roundness."),
        new_code_cell("whole = allocator.allocate(settings=allocator.with_overrides(settings, parts=('outer', 'inner', 'ball')))\n"
                      "print(allocator.spec_table(whole.spec))\n"
                      "for part in ('inner', 'ball'):\n"
                      "    whole.plot_amplitudes(part=part); plt.show()\n"
                      "whole.plot_campbell(); plt.show()"),
        new_markdown_cell("Ball order 2 has its radial lines at 2 f_b +/- f_c and its axial line at 2 f_b. At "
                          "5000 rpm the forward whirl 2 f_b + f_c lies inside the 571 Hz +/- 5 % band, so the "
                          "allocation checks it at every speed where a ball line crosses the band. What holds "
                          "the order is the bearing's contact requirement, which keeps every even ball order "
                          "below what the band would allow."),
        new_code_cell("f = surrogate.frequencies(whole.spec.system.bearing, 5000 * surrogate.RPM)\n"
                      "band = [b for b in whole.spec.forbidden_frequencies if b.frequency_hz == 571.0][0]\n"
                      "print(f'2 f_b + f_c at 5000 rpm = {2 * f.ball_spin + f.cage:.1f} Hz, band {band.band_hz[0]:.1f}-{band.band_hz[1]:.1f} Hz')\n"
                      "ball2 = [o for o in whole.spec.part('ball').orders if o.order == 2][0]\n"
                      "print('ball order 2:', round(ball2.max_amplitude_um, 5), 'um, held by', ', '.join(ball2.binding))\n"
                      "checks = [c for c in whole.spec.coupling_lines if (c.part_line or '').startswith('ball:2fb')]\n"
                      "top = max(checks, key=lambda c: c.line_um / c.limit_um)\n"
                      "print(f'{len(checks)} checks of its lines in the band; the highest: {top.part_line} {top.direction} '\n"
                      "      f'at {top.speed_rpm:.0f} rpm, {1e3 * top.line_um:.3f} nm of {1e3 * top.limit_um:.1f} nm')"),
        new_markdown_cell("Verifying the whole bearing simulates every part wavy at once (about four minutes "
                          "for two samples on two cores; the quick test run of this notebook skips it, the test "
                          "suite verifies a smaller whole-bearing case)."),
        new_code_cell("if not QUICK:\n"
                      "    res = allocator.verify(whole.spec, samples=2)\n"
                      "    print('passed:', res.passed)\n"
                      "    for c in res.all_at_once:\n"
                      "        print(c['requirement'], c['phases'], round(c['value_um'], 5), '<=', c['limit_um'],\n"
                      "              '(superposition', round(c['superposed_um'], 5), ')')"),
        new_markdown_cell("The parts interact where the verification found it: at one ball the approach holds the "
                          "outer race's waviness and the inner race's, and the Hertz contact's second-order term "
                          "has their product. An outer order a and an inner order b with a + b = l Z drive an axial "
                          "line at |l Z f_c - b f_s| that neither race makes alone, some of them next to the "
                          "81.7 Hz axial mode. The allocation budgets each such pair on its own line (through the "
                          "axial frequency response) and checks it where it crosses a coupled axial band."),
        new_code_cell("pairs = [c for c in whole.spec.coupling_lines if (c.part_line or '').startswith('races')]\n"
                      "top = max(pairs, key=lambda c: c.line_um / c.limit_um)\n"
                      "print(f'{len(pairs)} checks of the races\\' pair lines in coupled bands; the highest: {top.part_line} '\n"
                      "      f'at {top.frequency_hz:.1f} Hz, {top.speed_rpm:.0f} rpm: {1e3 * top.line_um:.3f} nm of {1e3 * top.limit_um:.1f} nm')"),
        new_markdown_cell("Each part goes on a drawing of its own: the spec in UPR bands rounded down to the "
                          "instrument's resolution, all parts checked again at once; and each race has its own "
                          "cheapest raceway route."),
        new_code_cell("print(allocator.drawing(whole.spec, 0.001, problem=whole.problem).table())\n"
                      "for part in ('outer', 'inner'):\n"
                      "    best = allocator.select_processes(whole.spec, part=part).cheapest\n"
                      "    print(part, 'race: cheapest route', best['route'] if best else 'none in the catalog')"),
        new_markdown_cell("## Limits that bind: the races' ball-pass orders\n\nWith the default limits contact "
                          "holds nearly every order of the whole bearing. Ten times tighter vibration limits "
                          "(radial 0.002 um, axial 0.0002 um, on a process able to hold 0.0002 um) forbid the "
                          "races' ball-pass orders: the inner race's 7 and 9 by the radial limit (lines "
                          "8 f_i - f_s and 8 f_i + f_s) and 8 by the axial one (8 f_i). Its 9 keeps about three "
                          "times its 7: both drive the same radial force, but 8 f_i + f_s lies further above the "
                          "209 Hz radial mode."),
        new_code_cell("over = allocator.with_overrides(settings, parts=('outer', 'inner', 'ball'), radial_limit_um=0.002,\n"
                      "                                axial_limit_um=0.0002)\n"
                      "tight = allocator.Settings(limits=over.limits, coupling=over.coupling, cost=over.cost,\n"
                      "                           process=allocator.ProcessFloors(floor_um=0.0002))\n"
                      "bound = allocator.allocate(settings=tight, cross_check=False)\n"
                      "for part in ('outer', 'inner'):\n"
                      "    print(part, 'race forbids', '; '.join(f'{f.order} ({f.reason})' for f in bound.spec.part(part).forbidden_orders))\n"
                      "inner = {o.order: o for o in bound.spec.part('inner').orders}\n"
                      "for k in (7, 8, 9):\n"
                      "    lo, hi = inner[k].line_frequencies_hz\n"
                      "    print(f'inner order {k}: {inner[k].max_amplitude_um:.5f} um, line {lo:.0f}-{hi:.0f} Hz')"),
        new_markdown_cell("A coupling line limit that binds (0.0004 um instead of 0.0015 um) makes the 571 Hz band "
                          "hold ball order 2, below every other even order."),
        new_code_cell("held = allocator.allocate(settings=allocator.with_overrides(settings, parts=('outer', 'inner', 'ball'),\n"
                      "                                                        line_limit_um=0.0004), cross_check=False)\n"
                      "b2 = [o for o in held.spec.part('ball').orders if o.order == 2][0]\n"
                      "print('ball order 2:', round(b2.max_amplitude_um, 5), 'um, held by', ', '.join(b2.binding))"),
        new_markdown_cell("## A ring of the whole bearing accepted by function\n\nA ring works when the bearing it "
                          "goes into meets every requirement with any mates within their tables. `check(..., "
                          "accept='function', part='inner')` judges it so: its measured amplitudes at their worst "
                          "phases and the other parts at their allowed amplitudes, every requirement on the dense "
                          "speed grid. This inner ring has order 5 (no ball-pass line) at 1.8 times its limit: the "
                          "table rejects it, function accepts it."),
        new_code_cell("theta = np.linspace(0.0, 360.0, 1024, endpoint=False)\n"
                      "limits = {o.order: o.max_amplitude_um for o in whole.spec.part('inner').orders}\n"
                      "amps = {k: 0.8 * a for k, a in limits.items()}\n"
                      "amps[5] = 1.8 * limits[5]\n"
                      "ring = allocator.Profile('inner ring, order 5 high', theta,\n"
                      "                         sum(a * np.sin(np.radians(k * theta) + k) for k, a in amps.items()))\n"
                      "for mode in ('spec', 'function'):\n"
                      "    r = allocator.check([ring], whole.spec, accept=mode, part='inner')[0]\n"
                      "    print(mode, 'ACCEPT' if r.accepted else 'REJECT', [x['order'] for x in r.rows if x['status'] == 'FAIL'])"),
    ],
    "03_process_selection_and_cost.ipynb": [
        new_markdown_cell("# 3. Process selection and a what-if cost study\n\nWhich routes of the built-in "
                          "catalog (its values are assumptions, docs/model.md section 8.1) can hold the function, "
                          "what a part costs per good part on each, and how that cost falls as the radial limit is "
                          "relaxed, for the order-resolved spec and for the uniform (conventional) one made with the "
                          "same catalog and yield model. Notebook 5 replaces the catalog with parts measured."),
        new_code_cell(QUICK + "import allocator\n"
                      "a = allocator.allocate(process='auto')\n"
                      "p = a.spec.process\n"
                      "for r in p['routes']:\n"
                      "    cost = f\"{r['cost_per_good_part']:.4f} per good part\" if r['feasible'] else r['reason'].split(': ')[-1]\n"
                      "    print(f\"{r['route']:<42} {cost}\")\n"
                      "print()\n"
                      "print('chosen:', p['route'], '| uniform spec:', p['uniform']['route'] or 'no route of the catalog makes it')"),
        new_markdown_cell("The cost-versus-function curve in process terms: each point is a process-aware "
                          "allocation; the label is the route chosen for the order-resolved spec."),
        new_code_cell("values = np.linspace(0.01, 0.05, 3 if QUICK else 9)\n"
                      "res = allocator.sweep('radial_limit_um', values, process='auto')\n"
                      "fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), layout='constrained')\n"
                      "allocator.plot_sweep(res, axes)  # the route named where it changes; both curves visible where they coincide\n"
                      "plt.show()"),
    ],
    "04_accepting_measured_parts.ipynb": [
        new_markdown_cell("# 4. Accepting measured parts: the two maxims\n\n"
                          "Functional tolerancing promises that every part meeting the spec works, and that no part "
                          "that works is rejected. `allocator.check` has two modes:\n\n"
                          "- `accept='spec'`: every order within its allowed amplitude. A sufficient condition: the "
                          "allocation made it hold for the worst phases, so it rejects many parts that work.\n"
                          "- `accept='function'`: the part's own vibration, predicted from its measured harmonics "
                          "*and phases* over the spec's whole speed range, against every requirement (with a 2 % "
                          "guard band). It accepts the parts that work.\n\n"
                          "Below, a population of synthetic parts that look like the built-in catalog's processes is "
                          "judged both ways, and the truth for each part is decided by full simulation."),
        new_code_cell(QUICK + "import allocator\n"
                      "spec = allocator.allocate().spec\n"
                      "parts = allocator.synthetic_parts(8 if QUICK else 40, spec.system.bearing.ball_count, seed=3)\n"
                      "profiles = [p.profile() for p in parts]\n"
                      "truth = allocator.simulated_function(spec, [p.waviness for p in parts])  # full model\n"
                      "works = [t['works'] for t in truth]\n"
                      "print(f'{\"mode\":<10} {\"accepted\":>9} {\"false accepts\":>14} {\"false rejects\":>14}')\n"
                      "by_mode = {}\n"
                      "for mode in ('spec', 'function'):\n"
                      "    by_mode[mode] = allocator.check(profiles, spec, accept=mode, predict=False)\n"
                      "    s = allocator.summarise(by_mode[mode], works)\n"
                      "    print(f\"{mode:<10} {s.accepted:>4} of {s.parts:<3} {s.false_accepts:>14} \"\n"
                      "          f\"{s.false_rejects:>14}   ({s.working_parts} parts work)\")"),
        new_markdown_cell("## A part that fails an order but works\n\n"
                          "A part rejected on order 7 or 9 is not scrap yet: judge it by function. Its predicted "
                          "vibration, the speed where it is worst and the orders that contribute most say why it "
                          "works (or not). On the shop floor: `wavetol check PART.csv --spec spec.json "
                          "--accept function`."),
        new_code_cell("spec_res, func_res = by_mode['spec'], by_mode['function']\n"
                      "i = next((j for j, (a, b) in enumerate(zip(spec_res, func_res)) if b.accepted and not a.accepted), 0)\n"
                      "print(parts[i].name, 'fails orders', spec_res[i].failing_orders, 'in spec mode;',\n"
                      "      'by function:', 'ACCEPT' if func_res[i].accepted else 'REJECT')\n"
                      "for key in ('radial', 'axial'):\n"
                      "    f = func_res[i].function[key]\n"
                      "    print(f\"  {key}: {f['value_um']:.4f} um of {f['limit_um']:.4f} at {f['speed_rpm']:.0f} rpm, \"\n"
                      "          f\"orders {f['top_orders']} contribute most (full model: {truth[i][key]['value']:.4f} um)\")\n"
                      "for c in func_res[i].function['coupling']:\n"
                      "    print(f\"  coupling l{c['line']} {c['direction']}: {c['value_um']:.5f} um of {c['limit_um']:.4f}\")"),
        new_code_cell("a = allocator.harmonic_amplitudes(profiles[i], 34)\n"
                      "fig, ax = plt.subplots(figsize=(9, 3.5))\n"
                      "ax.bar(range(1, 35), a, color='0.6', label=f'measured ({parts[i].name})')\n"
                      "ax.step(spec.part('outer').order_numbers, spec.part('outer').amplitudes_um, where='mid', color='r', label='allowed (spec)')\n"
                      "bad = spec_res[i].failing_orders\n"
                      "bad_in = [k for k in bad if k <= 34]\n"
                      "ax.bar(bad_in, a[np.array(bad_in, dtype=int) - 1], color='r', label='failing order')\n"
                      "ax.set_yscale('log'); ax.set_ylim(1e-5, 0.1); ax.set_xlabel('order [UPR]')\n"
                      "ax.set_ylabel('amplitude [um]'); ax.legend(loc='upper left', bbox_to_anchor=(1.01, 1.0))\n"
                      "fig.tight_layout(); plt.show()"),
    ],
    "05_capability_loop.ipynb": [
        new_markdown_cell("# 5. From measured parts to a spec and back: the capability loop\n\n"
                          "A shop measures 30 rings from each of two processes, learns their capability order by "
                          "order (`wavetol capability`), lets the allocation choose the route by cost per good part "
                          "(`wavetol allocate --process auto --catalog`), compares with the uniform spec, and checks "
                          "new rings against the spec. The 'measured' rings here are synthetic: a form-heavy process "
                          "(cheap: 0.05 um of form at 2-4 UPR, 0.0035 um of waviness) and a flat precision one "
                          "(twice the cost: 0.0035 um everywhere), amplitudes Rayleigh distributed, phases uniform."),
        new_code_cell(QUICK + "import allocator\n"
                      "rng = np.random.default_rng(7)\n"
                      "ks = np.arange(2, 51)\n"
                      "theta = np.radians(np.arange(1024) * 360 / 1024)\n"
                      "Z99 = np.sqrt(-2 * np.log(1 - 0.9973))\n"
                      "def measure(quantiles_um, n, name):\n"
                      "    out = []\n"
                      "    for i in range(n):\n"
                      "        a = quantiles_um / Z99 * rng.rayleigh(1.0, ks.size)\n"
                      "        r = np.sin(np.outer(theta, ks) + rng.uniform(0, 2 * np.pi, ks.size)) @ a\n"
                      "        out.append(allocator.Profile(f'{name}{i:02d}', np.degrees(theta), r))\n"
                      "    return out\n"
                      "shape = {'form_heavy': np.where(ks <= 4, 0.05, 0.0035), 'precision': np.full(ks.size, 0.0035)}\n"
                      "batches = {name: measure(q, 30, name) for name, q in shape.items()}\n"
                      "studies = {name: allocator.capability_study(batches[name], name, cost)\n"
                      "           for name, cost in (('form_heavy', 1.0), ('precision', 2.0))}\n"
                      "for s in studies.values():\n"
                      "    print(s, '| bands:', [(lo, hi, round(a, 4)) for lo, hi, a in s.bands])"),
        new_markdown_cell("Each order's 99.73 % quantile with its 99 % interval (the default; exact for Rayleigh parts: "
                          "30 parts give x0.81 to x1.30), against the truth the parts were drawn from."),
        new_code_cell("fig, ax = plt.subplots(figsize=(9, 3.5))\n"
                      "for (name, s), c in zip(studies.items(), ('C0', 'C1')):\n"
                      "    q = np.array([o.quantile_um for o in s.orders])\n"
                      "    lo = np.array([o.interval_um[0] for o in s.orders]); hi = np.array([o.interval_um[1] for o in s.orders])\n"
                      "    ax.errorbar(ks, q, yerr=[q - lo, hi - q], fmt='o', ms=3, color=c, label=f'{name}: learned')\n"
                      "    ax.step(ks, shape[name], where='mid', color=c, lw=0.8, label=f'{name}: truth')\n"
                      "ax.set_yscale('log'); ax.set_xlabel('order [UPR]'); ax.set_ylabel('99.73 % amplitude [um]')\n"
                      "ax.legend(); fig.tight_layout(); plt.show()"),
        new_markdown_cell("The two entries make a catalog; the allocation tries each route and keeps the lowest cost per "
                          "good part, for the order-resolved spec and for the uniform one."),
        new_code_cell("catalog = 'shop_catalog.toml'  # what `wavetol capability ... --out shop_catalog.toml [--append]` writes\n"
                      "with open(catalog, 'w') as fh:\n"
                      "    fh.write('\\n'.join(s.catalog_entry() for s in studies.values()))\n"
                      "a = allocator.allocate(process='auto', catalog=catalog)\n"
                      "p = a.spec.process\n"
                      "print('order-resolved spec:', p['route'], f\"{p['cost_per_good_part']:.4f} per good part\")\n"
                      "u = p['uniform']\n"
                      "print('uniform spec       :', u['route'] or 'no route', f\"{u['cost_per_good_part']:.4f} per good part\" if u['cost_per_good_part'] else '')"),
        new_markdown_cell("New rings from the chosen process, checked against the spec: by spec (every order within its "
                          "amplitude) and by function (each ring's own predicted vibration)."),
        new_code_cell("new = measure(shape[p['route']] if p['route'] in shape else shape['precision'], 6 if QUICK else 20, 'new')\n"
                      "for mode in ('spec', 'function'):\n"
                      "    res = allocator.check(new, a.spec, accept=mode, predict=False)\n"
                      "    s = allocator.summarise(res)\n"
                      "    print(f'{mode:<9} accepted {s.accepted} of {s.parts}; rejecting orders {s.rejecting_orders[:5]}')"),
    ],
    "06_test_rig_and_speed.ipynb": [
        new_markdown_cell("# 6. The ISO 15242 test rig beside the machine, the bearing at speed, and a load zone\n\n"
                          "A bearing maker grades a bearing by its outer ring's radial velocity on a test rig, in three "
                          "bands (low 50-300 Hz, medium 300-1800 Hz, high 1800-10,000 Hz). Here Table 1's outer race "
                          "is allocated for the machine's limits *and* three band limits, with the high orders the "
                          "high band needs (orders up to 777 at 1800 rpm) in the linear regime (docs/model.md 11.1)."),
        new_code_cell(QUICK + "import allocator\nimport surrogate\n"
                      "rig = surrogate.TestRig(axial_load_n=100.0, outer_ring_mass_kg=0.12, standard='ISO 15242-3',\n"
                      "                        low_um_s=10.0, medium_um_s=150.0, high_um_s=3000.0)\n"
                      "a = allocator.allocate(settings=allocator.Settings(test_rig=rig))\n"
                      "for b in a.spec.test_rig['bands']:\n"
                      "    print(f\"{b['name']:<7} limit {b['limit_um_s']:>6g} um/s: allocated {b['predicted_um_s']:8.4g}, \"\n"
                      "          f\"uniform spec {b['uniform_um_s']:8.4g} (lines {b['lines'][0]}-{b['lines'][-1]})\")\n"
                      "print(len(a.spec.test_rig['high_orders']), 'high orders allocated')"),
        new_code_cell("a.plot_rig()\nplt.show()"),
        new_markdown_cell("The rig's verdict by full simulation: the whole outer race (table and high orders) on the "
                          "rig, each line's two orders in step at the transducer (the worst case the allocation "
                          "budgets)."),
        new_code_cell("v = allocator.verify_rig(a.spec, samples=0 if QUICK else 2)\n"
                      "for b in v['bands']:\n"
                      "    print(f\"{b['name']:<7} {b['worst_um_s']:8.4g} um/s = {b['ratio_to_limit']:.3f} x its limit\")\n"
                      "print('passed' if v['passed'] else 'FAILED')"),
        new_markdown_cell("At speed the balls have mass: their centrifugal force loads the outer contacts more, at a "
                          "smaller angle than the inner ones, and a lightly preloaded pair softens (docs/model.md "
                          "3.2). The dynamics keeps massless balls; this is what ball inertia would change."),
        new_code_cell("system = surrogate.default_system()\n"
                      "speeds = [1000, 2000, 3000, 4000, 5000, 6000]\n"
                      "states = [surrogate.static_state(system, s).at_speed for s in speeds]\n"
                      "radial = [st['natural_frequencies_hz'][1]['frequency_hz'] for st in states]\n"
                      "plain = [st['without_gyroscopic']['natural_frequencies_hz'][1]['frequency_hz'] for st in states]\n"
                      "fig, ax = plt.subplots(figsize=(7, 4), layout='constrained')\n"
                      "ax.plot(speeds, radial, 'o-', label='balls with mass (outer-raceway control)')\n"
                      "ax.plot(speeds, plain, 's--', label='without the gyroscopic moment')\n"
                      "ax.axhline(surrogate.static_state(system).natural_frequencies_hz[1]['frequency_hz'], color='k', lw=0.8, label='massless balls')\n"
                      "ax.set_xlabel('speed [rpm]'); ax.set_ylabel('radial natural frequency [Hz]'); ax.legend()\n"
                      "plt.show()\n"
                      "print(f\"6000 rpm: centrifugal force {states[-1]['centrifugal_force_n']:.3f} N per ball\")"),
        new_markdown_cell("## A deep-groove bearing under a radial load: a load zone\n\n"
                          "A 6205-like bearing with 15 um clearance under 500 N radial carries the load on 3 of its 9 "
                          "balls. Every outer-race order then drives every ball-pass line, and how much depends on "
                          "where the wave's crests stand against the zone. `allocate` builds the outer race's linear "
                          "surrogate by Hill's method (checked against the full model at the top of its domain) and "
                          "allocates each order's forward and backward whirl on every line at its worst orientation "
                          "(docs/model.md 3.4)."),
        new_code_cell("CASE = \"\"\"\n[bearing]\nkind = 'deep_groove'\narrangement = 'single'\nball_count = 9\n"
                      "ball_diameter_mm = 7.94\npitch_diameter_mm = 39.04\ninner_groove_radius_mm = 4.1288\n"
                      "outer_groove_radius_mm = 4.2082\nbore_diameter_mm = 25.0\ninner_ring_diameter_mm = 31.1\n"
                      "outer_ring_diameter_mm = 46.98\nradial_clearance_um = 15.0\n[operation]\nradial_load_n = 500.0\n"
                      "shaft_mass_kg = 10.0\n[limits]\nspeed_range_rpm = [1750, 1800]\nradial_limit_um = 0.25\n"
                      "[coupling]\nnatural_margin = 0.04\n\"\"\"\n"
                      "system, settings = allocator.load_case(CASE)\n"
                      "lz = allocator.allocate(system, settings, report=print)\n"
                      "model = lz.problem.surrogate\n"
                      "orders = list(range(6, 13))\n"
                      "for k in orders:\n"
                      "    g = [float(model.gain(k, 1775.0, f'l{m}_radial')[0]) for m in (1, 2, 3)]\n"
                      "    print(f'order {k:>2}: lines 1-3 at {g[0]:.3f}, {g[1]:.3f}, {g[2]:.3f} um per um')"),
        new_code_cell("lz.plot_campbell()\nplt.show()"),
    ],
}

for name, cells in NOTEBOOKS.items():
    nb = new_notebook(cells=cells)
    for i, cell in enumerate(nb.cells):  # ids from the position: a rebuild changes only what changed
        cell.id = f"cell-{i:02d}"
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nbformat.write(nb, HERE / name)
    print("wrote", HERE / name)
