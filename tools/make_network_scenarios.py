"""Write scenarios/sherwin55.toml and scenarios/circle_of_willis.toml from the review's tables.

A maintenance tool, not needed at run time: the TOML files it writes are the
deliverable and are committed.  It reads the two longtables of the review's LaTeX
source (labels "tab:full artery" and "tab:circle of willis"; the source is not part of
this repository, give its path), converts them to SI (the tables give beta in 1e8 Pa/m,
lengths and A0 in cm and cm^2, the circle of Willis' TOTAL peripheral resistance in
1e9 Pa s m^-3), and writes the topology of the review's (lost) network figures, below as
data, as explicit [[junctions]].

    python tools/make_network_scenarios.py path/to/one_d_blood_flow_review.tex

It also prints every disagreement between the circle-of-Willis table and
openBF's circle_of_willis.yaml (scenarios/data/alastruey2007_circle_of_willis/).
"""
from __future__ import annotations

import math
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
INLET = "data/alastruey2007_circle_of_willis/circle_of_willis_inlet.dat"
COW_YAML = ROOT / "scenarios" / "data" / "alastruey2007_circle_of_willis" / "circle_of_willis.yaml"

# the 55-artery systemic network: parent -> daughter 1 + daughter 2
SHERWIN_JUNCTIONS = [
    (1, 2, 3), (3, 4, 5), (4, 6, 7), (7, 8, 9), (9, 10, 11), (5, 12, 13), (2, 14, 15),
    (15, 16, 17), (14, 18, 19), (19, 20, 21), (21, 22, 23), (23, 24, 25), (18, 26, 27),
    (27, 28, 29), (29, 30, 31), (30, 32, 33), (28, 34, 35), (35, 36, 37), (37, 38, 39),
    (39, 40, 41), (41, 42, 43), (43, 44, 45), (44, 46, 47), (46, 48, 49), (42, 50, 51),
    (50, 52, 53), (52, 54, 55),
]
SHERWIN_TERMINALS = [6, 8, 10, 11, 12, 13, 16, 17, 20, 22, 24, 25, 26, 31, 32, 33, 34, 36, 38,
                     40, 45, 47, 48, 49, 51, 53, 54, 55]

# the 33-vessel circle of Willis: (parents, daughters)
COW_JUNCTIONS = [
    ((1,), (2, 3), "aortic root"),
    ((2,), (4, 5), "arch I -> arch II + L common carotid"),
    ((3,), (6, 7), "brachiocephalic -> R common carotid + R subclavian"),
    ((4,), (8, 9), "arch II -> thoracic aorta + L subclavian"),
    ((5,), (10, 11), "L CCA -> L ECA + L ICA"),
    ((6,), (12, 13), "R CCA -> R ICA + R ECA"),
    ((7,), (14, 15), "R subclavian -> R vertebral + R brachial"),
    ((9,), (16, 17), "L subclavian -> L brachial + L vertebral"),
    ((11,), (18, 19), "L ICA -> L ICA II + L PCoA"),
    ((12,), (21, 20), "R ICA -> R ICA II + R PCoA"),
    ((14, 17), (22,), "vertebrals -> basilar (anastomosis)"),
    ((22,), (27, 28), "basilar -> L PCA P1 + R PCA P1"),
    ((18,), (23, 25), "L ICA II -> L MCA + L ACA A1"),
    ((21,), (24, 26), "R ICA II -> R MCA + R ACA A1"),
    ((25,), (29, 31), "L ACA A1 -> L ACA A2 + ACoA"),
    ((26, 31), (30,), "R ACA A1 + ACoA -> R ACA A2 (anastomosis)"),
    ((27, 19), (32,), "L PCA P1 + L PCoA -> L PCA P2 (anastomosis)"),
    ((28, 20), (33,), "R PCA P1 + R PCoA -> R PCA P2 (anastomosis)"),
]
COW_TERMINALS = [8, 10, 13, 15, 16, 23, 24, 29, 30, 32, 33]


def _table_rows(tex, label):
    """Data rows ``n & name & ... \\\\`` of the longtable with this label."""
    start = tex.index(r"\label{" + label + "}")
    end = tex.index(r"\end{longtable}", start)
    rows = []
    for line in tex[start:end].splitlines():
        line = line.strip()
        if not re.match(r"^\d+\s*&", line):
            continue
        cells = [c.strip() for c in line.rstrip("\\").rstrip().rstrip("\\").split("&")]
        rows.append(cells)
    return rows


def _name(text):
    """'R. Subclavian \\MakeUppercase{\\romannumeral 1}' -> 'r_subclavian_1'."""
    text = re.sub(r"\\MakeUppercase\{\\romannumeral\s*(\d+)\}", r" \1", text)
    text = text.replace("Int ", "Int. ")
    text = re.sub(r"[^A-Za-z0-9]+", "_", text).strip("_").lower()
    return text


def _pretty(label):
    """'R. Subclavian \\MakeUppercase{\\romannumeral 1}' -> 'R. Subclavian I'."""
    roman = {"1": "I", "2": "II", "3": "III", "4": "IV", "5": "V"}
    return re.sub(r"\\MakeUppercase\{\\romannumeral\s*(\d+)\}", lambda m: roman[m.group(1)], label)


def _num(text):
    return None if text.strip() in ("-", "") else float(text)


def _fmt(x):
    return f"{x:.6g}"


def sherwin_rows(tex):
    rows = []
    for c in _table_rows(tex, "tab:full artery"):
        n, name, L_cm, A0_cm2, beta_e8, Rt = c
        rows.append(dict(n=int(n), label=name, name=_name(name), L=float(L_cm) * 1e-2,
                         A0=float(A0_cm2) * 1e-4, beta=float(beta_e8) * 1e8, Rt=_num(Rt)))
    assert [r["n"] for r in rows] == list(range(1, 56)), "55-artery table not read completely"
    return rows


def cow_rows(tex):
    rows = []
    for c in _table_rows(tex, "tab:circle of willis"):
        n, name, L_cm, r_cm, h_cm, E_e6, R_e9, C_e10 = c
        rows.append(dict(n=int(n), label=name, name=_name(name), L=float(L_cm) * 1e-2,
                         r=float(r_cm) * 1e-2, h=float(h_cm) * 1e-2, E=float(E_e6) * 1e6,
                         R=None if _num(R_e9) is None else float(R_e9) * 1e9,
                         C=None if _num(C_e10) is None else float(C_e10) * 1e-10))
    assert [r["n"] for r in rows] == list(range(1, 34)), "circle-of-Willis table not read completely"
    return rows


def _header(name, description, comment):
    return (comment + "\n\n[scenario]\n"
            f'name = "{name}"\nunits = "SI"\ndescription = "{description}"\n\n'
            "[blood]\nrho = 1060.0    # kg/m^3\nmu = 4.0e-3     # Pa s\n\n")


def _inlet_port(vessel):
    return ("[[ports]]\n"
            'name = "inlet"\n'
            f'at = "{vessel}:proximal"\n'
            'type = "flow"\n'
            "# t [s], Q [m^3/s], period 1.0 s.  The file is a digitised curve whose times step\n"
            "# back 4 times (by up to 1.4 ms): lookup = \"openbf\" reads it as openBF does (first\n"
            "# interval in file order that brackets t).\n"
            f'waveform = {{ file = "{INLET}", lookup = "openbf" }}\n\n')


def _junction_block(names, parents, daughters, name, comment):
    ends = [f'"{names[p]}:distal"' for p in parents] + [f'"{names[d]}:proximal"' for d in daughters]
    return (f"[[junctions]]   # {comment}\n"
            f'name = "{name}"\n'
            f"ends = [{', '.join(ends)}]\n\n")


def _probes(rows):
    out = []
    for r in rows:
        out.append(f'[[probes]]\nname = "v{r["n"]}"\nvessel = "{r["name"]}"\nfraction = 0.5\n\n')
    return "".join(out)


def write_sherwin55(tex, path):
    rows = sherwin_rows(tex)
    names = {r["n"]: r["name"] for r in rows}
    assert len(set(names.values())) == 55
    assert sorted(SHERWIN_TERMINALS) == sorted(r["n"] for r in rows if r["Rt"] is not None)
    comment = (
        "# The review's 55-artery systemic network (Kim & Tithof, table \"full artery\", after\n"
        "# Sherwin et al. 2003), reflective outlets with the table's R_t, topology of\n"
        "# the review's lost figure (27 bifurcations, written out as [[junctions]]).\n"
        "# Units converted to SI (the table's units): lengths cm -> m, A0 cm^2 -> m^2,\n"
        "# beta in 1e8 Pa/m -> Pa/m (ascending aorta 0.023 -> 2.3e6 Pa/m).\n"
        "# Inflow: the review gives none for this network; we use the aortic-root flow of\n"
        "# Alastruey et al. 2007 from openBF's circle-of-Willis model\n"
        f"# ({INLET}, Apache-2.0), period 1.0 s.\n"
        "# The table gives no blood properties: rho = 1060 kg/m^3, mu = 4 mPa s and gamma = 2\n"
        "# (parabolic profile), as in the review's verification cases.\n"
        "# Cells of 1 mm (cell_size = 1e-3; the shortest vessels, 1 cm, get 10 cells).\n"
        "# Probes v1..v55 sit at every vessel's midpoint, named after the table's numbers.\n"
        "# Generated by tools/make_network_scenarios.py; edit either, they are plain data.")
    out = [_header("sherwin55", "55-artery systemic network (Sherwin et al. 2003), reflective outlets",
                   comment)]
    out.append("[run]\nperiod = 1.0        # s (inflow period)\nmax_cycles = 30\n"
               "tolerance = 1.0     # mmHg: cycle-to-cycle max RMSE of pressure over the probes\n"
               "output_dt = 1.0e-3  # s (cfl: the integrator's default, hemo_fmu.integrators)\n\n")
    for r in rows:
        out.append(
            f'[[vessels]]   # {r["n"]}: {_pretty(r["label"])}\n'
            f'name = "{r["name"]}"\n'
            f'length = {_fmt(r["L"])}     # m\n'
            f'A0 = {_fmt(r["A0"])}     # m^2\n'
            f'beta = {_fmt(r["beta"])}     # Pa/m\n'
            "gamma = 2\n"
            "cell_size = 1.0e-3\n\n")
    out.append(_inlet_port(names[1]))
    for r in rows:
        if r["Rt"] is not None:
            out.append(f'[[ports]]\nname = "outlet_{r["n"]}"\nat = "{r["name"]}:distal"\n'
                       f'type = "reflective"\nRt = {r["Rt"]}\n\n')
    for p, d1, d2 in SHERWIN_JUNCTIONS:
        out.append(_junction_block(names, (p,), (d1, d2), f"node_{p}", f"{p} -> {d1} + {d2}"))
    out.append(_probes(rows))
    path.write_text("".join(out).rstrip() + "\n")


def write_circle_of_willis(tex, path):
    rows = cow_rows(tex)
    names = {r["n"]: r["name"] for r in rows}
    assert len(set(names.values())) == 33
    assert sorted(COW_TERMINALS) == sorted(r["n"] for r in rows if r["R"] is not None)
    comment = (
        "# The review's 33-vessel aorta + circle of Willis (Kim & Tithof, table \"circle of willis\",\n"
        "# after Alastruey et al. 2007), 3-element Windkessel outlets, topology of\n"
        "# the review's lost figure (written out as [[junctions]]; the circle is a loop).\n"
        "# Units converted to SI: lengths, radii and wall thickness cm -> m, E in 1e6 Pa -> Pa,\n"
        "# beta = sqrt(pi) h E / (A0 (1 - nu^2)) with nu = 0.5, A0 = pi r0^2.\n"
        "# Windkessels: the table's resistance (1e9 Pa s m^-3) is the TOTAL\n"
        "# peripheral resistance R_total; R1 is left at its default rho c0 / A0 of the outlet\n"
        "# and R2 = R_total - R1; C in 1e-10 m^3/Pa.\n"
        "# rho = 1060 kg/m^3, mu = 4 mPa s, gamma = 9 (the flat profile openBF uses for this model).\n"
        "# Inflow: the aortic-root flow of Alastruey et al. 2007, from openBF (Apache-2.0):\n"
        f"# {INLET}.\n"
        "# Cells of 1 mm (cell_size = 1e-3); the ACoA (3 mm) gets 3 cells, the 5 mm vessels 5.\n"
        "# Probes v1..v33 sit at every vessel's midpoint, named after the table's numbers.\n"
        "# PCoA orientation (19, 20): from the ICA node to the PCA node\n"
        "# (openBF's YAML points them the other way; same network, flow sign flipped).\n"
        "# Generated by tools/make_network_scenarios.py; edit either, they are plain data.")
    out = [_header("circle_of_willis", "33-vessel aorta and circle of Willis (Alastruey et al. 2007)",
                   comment)]
    out.append("[run]\nperiod = 1.0        # s (inflow period)\nmax_cycles = 30\n"
               "tolerance = 1.0     # mmHg: cycle-to-cycle max RMSE of pressure over the probes\n"
               "output_dt = 1.0e-3  # s (cfl: the integrator's default, hemo_fmu.integrators)\n\n")
    for r in rows:
        out.append(
            f'[[vessels]]   # {r["n"]}: {_pretty(r["label"])}\n'
            f'name = "{r["name"]}"\n'
            f'length = {_fmt(r["L"])}     # m\n'
            f'radius = {_fmt(r["r"])}     # m\n'
            f'h = {_fmt(r["h"])}     # m\n'
            f'E = {_fmt(r["E"])}     # Pa\n'
            "nu = 0.5\n"
            "gamma = 9\n"
            "cell_size = 1.0e-3\n\n")
    out.append(_inlet_port(names[1]))
    for r in rows:
        if r["R"] is not None:
            out.append(f'[[ports]]   # R1 = rho c0 / A0 (default), R2 = R_total - R1\n'
                       f'name = "outlet_{r["n"]}"\nat = "{r["name"]}:distal"\n'
                       f'type = "windkessel"\nR_total = {_fmt(r["R"])}     # Pa s m^-3\n'
                       f'C = {_fmt(r["C"])}     # m^3/Pa\nP_out = 0.0\n\n')
    for parents, daughters, text in COW_JUNCTIONS:
        node = "node_" + "_".join(str(p) for p in parents)
        out.append(_junction_block(names, parents, daughters, node,
                                   f"{' + '.join(map(str, parents))} -> {' + '.join(map(str, daughters))}: {text}"))
    out.append(_probes(rows))
    path.write_text("".join(out).rstrip() + "\n")


def compare_with_openbf_yaml(tex):
    """Every difference between the review's circle-of-Willis table and openBF's YAML."""
    import yaml

    from hemo_fmu.openbf import read_yaml

    rows = {r["n"]: r for r in cow_rows(tex)}
    data = read_yaml(COW_YAML)
    notes = []
    ynodes = {}
    for v in data["network"]:
        n = int(v["label"].split("-")[0])
        r = rows[n]
        ynodes[n] = (v["sn"], v["tn"])
        checks = [("L", v["L"], r["L"]), ("R0", v.get("Rp"), r["r"]), ("Rd", v.get("Rd"), r["r"]),
                  ("E", v["E"], r["E"])]
        if r["R"] is not None:
            checks += [("R (YAML R1)", v.get("R1"), r["R"]), ("C (YAML Cc)", v.get("Cc"), r["C"])]
        for key, got, want in checks:
            if got is None or not math.isclose(got, want, rel_tol=1e-9):
                notes.append(f"vessel {n}: {key}: YAML {got} vs table {want}")
        M = v.get("M")
        if M is not None and M != round(r["L"] * 1e3):
            notes.append(f"vessel {n}: YAML M = {M} for L = {r['L'] * 1e3:.3g} mm")
        if "h0" not in v:
            R0 = v["Rp"]
            h_avolio = R0 * (0.2802 * math.exp(-505.3 * R0) + 0.1324 * math.exp(-11.14 * R0))
            if not math.isclose(h_avolio, r["h"], rel_tol=0.02):
                notes.append(f"vessel {n}: no h0 in YAML -> openBF's h0(R0) = {h_avolio * 1e3:.3f} mm vs "
                             f"table h = {r['h'] * 1e3:.3f} mm")
        for key in v:
            if key in ("gamma profile",):
                notes.append(f"vessel {n}: key 'gamma profile' (openBF reads 'gamma_profile')")
        if r["R"] is not None and "R2" not in v:
            notes.append(f"vessel {n}: YAML gives R1 (total) without R2")
    # topology: parents/daughters per node in the YAML vs the tables above
    def graph(nodes):
        out = set()
        for node in {sn for sn, _ in nodes.values()} | {tn for _, tn in nodes.values()}:
            parents = frozenset(n for n, (sn, tn) in nodes.items() if tn == node)
            daughters = frozenset(n for n, (sn, tn) in nodes.items() if sn == node)
            if parents and daughters:
                out.add((parents, daughters))
        return out

    ours = {(frozenset(p), frozenset(d)) for p, d, _ in COW_JUNCTIONS}
    theirs = graph(ynodes)
    for j in sorted(ours - theirs, key=str):
        notes.append(f"junction only in the tables above: {sorted(j[0])} -> {sorted(j[1])}")
    for j in sorted(theirs - ours, key=str):
        notes.append(f"junction only in the YAML: {sorted(j[0])} -> {sorted(j[1])}")
    flipped = {n: (tn, sn) if n in (19, 20) else (sn, tn) for n, (sn, tn) in ynodes.items()}
    same = graph(flipped) == ours
    notes.append(f"graphs identical once the YAML's vessels 19 and 20 are reversed: {same}")
    return notes


def main(argv):
    if len(argv) < 2:
        sys.exit("usage: python tools/make_network_scenarios.py path/to/one_d_blood_flow_review.tex")
    tex = Path(argv[1]).read_text()
    write_sherwin55(tex, ROOT / "scenarios" / "sherwin55.toml")
    write_circle_of_willis(tex, ROOT / "scenarios" / "circle_of_willis.toml")
    print("wrote scenarios/sherwin55.toml, scenarios/circle_of_willis.toml")
    try:
        notes = compare_with_openbf_yaml(tex)
    except ImportError as exc:  # pragma: no cover
        print(f"(no comparison with the openBF YAML: {exc})")
        return
    print(f"circle of Willis, review table vs openBF YAML: {len(notes)} differences")
    for n in notes:
        print("  " + n)


if __name__ == "__main__":
    main(sys.argv)
