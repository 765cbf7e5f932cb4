"""A FreeCAD document optimised end to end with surfsup (issue "Embedding in CAD workflows").

Builds a parametric funnel in a FreeCAD document -- a Part cylinder minus a cone, its dimensions in
the document's spreadsheet (mm) -- turns the document's geometry into a surfsup design problem
(problems/funnel.toml's scene, objective and optimiser, with the funnel read from the document),
optimises r1 and r2 with the shipped learned model, writes them back into the spreadsheet,
recomputes the solid, saves the document (.FCStd) and a STEP file of the optimised solid, and reads
the STEP file back to check it is one valid solid.

Run headless from the repository root (after scripts/setup --cad):
    freecadcmd examples/freecad/optimize_funnel.py
Environment (all optional):
    SURFSUP_PYTHONPATH        folder of the built module (default build/python)
    SURFSUP_OUT               output folder (default results/freecad_funnel)
    SURFSUP_MAX_EVALUATIONS   override the problem's max_evaluations (e.g. 3 for a quick run)
Writes to SURFSUP_OUT: problem.toml (the problem built from the document), design/ (the surfsup
run, as `surfsup design problem.toml` writes it), funnel_initial.FCStd / .step,
funnel_optimized.FCStd / .step, result.json (radii before and after, mm and m).
"""
import json
import os
import re
import sys

import FreeCAD as App
import Part

sys.path.insert(0, os.path.abspath(os.environ.get("SURFSUP_PYTHONPATH", "build/python")))
import surfsup  # noqa: E402

OUT = os.path.abspath(os.environ.get("SURFSUP_OUT", "results/freecad_funnel"))
TEMPLATE = "problems/funnel.toml"
os.makedirs(OUT, exist_ok=True)

# ---- the parametric document ------------------------------------------------------------------
doc = App.newDocument("funnel")
sheet = doc.addObject("Spreadsheet::Sheet", "Parameters")
# Aliases carry the unit: "r1" alone would read as the cell R1.
params = {"R": 300.0, "H": 200.0, "r1": 160.0, "r2": 50.0, "cx": 500.0, "cy": 500.0, "cz": 250.0}  # mm
cells = {}
for row, (name, value) in enumerate(params.items(), start=1):
    cells[name] = f"B{row}"
    sheet.set(f"A{row}", name + " (mm)")
    sheet.set(cells[name], str(value))
    sheet.setAlias(cells[name], name + "_mm")
# The cut cone extends e = 1 mm past both faces with the same slope (as surfsup's funnel does), so
# the boolean has no coplanar faces.
sheet.set("A8", "e (mm)")
sheet.set("B8", "1")
sheet.setAlias("B8", "e_mm")
doc.recompute()

body = doc.addObject("Part::Cylinder", "Body")
body.setExpression("Radius", "Parameters.R_mm")
body.setExpression("Height", "Parameters.H_mm")
body.setExpression(".Placement.Base.x", "Parameters.cx_mm")
body.setExpression(".Placement.Base.y", "Parameters.cy_mm")
body.setExpression(".Placement.Base.z", "Parameters.cz_mm - Parameters.H_mm / 2")
hole = doc.addObject("Part::Cone", "Hole")
slope = "(Parameters.r1_mm - Parameters.r2_mm) / Parameters.H_mm"
hole.setExpression("Radius1", f"Parameters.r2_mm - Parameters.e_mm * {slope}")
hole.setExpression("Radius2", f"Parameters.r1_mm + Parameters.e_mm * {slope}")
hole.setExpression("Height", "Parameters.H_mm + 2 * Parameters.e_mm")
hole.setExpression(".Placement.Base.x", "Parameters.cx_mm")
hole.setExpression(".Placement.Base.y", "Parameters.cy_mm")
hole.setExpression(".Placement.Base.z", "Parameters.cz_mm - Parameters.H_mm / 2 - Parameters.e_mm")
funnel = doc.addObject("Part::Cut", "Funnel")
funnel.Base = body
funnel.Tool = hole
doc.recompute()
if not funnel.Shape.isValid():
    raise RuntimeError("the initial funnel solid is not valid")
doc.saveAs(os.path.join(OUT, "funnel_initial.FCStd"))
funnel.Shape.exportStep(os.path.join(OUT, "funnel_initial.step"))


# ---- the document's geometry as a surfsup problem ----------------------------------------------
def mm(v):
    return float(v.Value) if hasattr(v, "Value") else float(v)


def document_surface():
    """The funnel of the document, read from its solids (not the spreadsheet), in metres."""
    R, H = mm(body.Radius) / 1000, mm(body.Height) / 1000
    e = mm(sheet.get("B8")) / 1000
    # Undo the cone's extension past the faces: radius at the body's bottom and top faces.
    slope = (mm(hole.Radius2) - mm(hole.Radius1)) / 1000 / (H + 2 * e)
    r2 = mm(hole.Radius1) / 1000 + e * slope
    r1 = mm(hole.Radius2) / 1000 - e * slope
    base = body.Placement.Base
    centre = (base.x / 1000, base.y / 1000, base.z / 1000 + H / 2)
    return R, H, r1, r2, centre


R, H, r1, r2, centre = document_surface()
with open(TEMPLATE) as f:
    template = f.read()
surface = (f"surface = {{ type = \"funnel\", R = {R!r}, H = {H!r}, r1 = {r1!r}, r2 = {r2!r}, "
           f"transform = {{ translate = [{centre[0]!r}, {centre[1]!r}, {centre[2]!r}] }} }}")
text, n = re.subn(r"^surface = .*$", surface, template, count=1, flags=re.M)
if n != 1:
    raise RuntimeError(f"{TEMPLATE}: no [design] surface line to replace")
text = re.sub(r"^name = .*$", 'name = "freecad_funnel"', text, count=1, flags=re.M)
problem_path = os.path.join(OUT, "problem.toml")
with open(problem_path, "w") as f:
    f.write(text)

problem = surfsup.Problem.from_string(text, problem_path)
names = [p["name"] for p in problem.parameters]
print(f"surfsup {surfsup.__version__}: {problem.name}, free parameters {names}, start {list(problem.design)}")
limit = os.environ.get("SURFSUP_MAX_EVALUATIONS")


def progress(k, J, theta):
    print(f"  evaluation {k}: J = {J:.6g} at {', '.join(f'{n} = {v:.5g}' for n, v in zip(names, theta))}", flush=True)
    return True


result = problem.optimize(os.path.join(OUT, "design"), progress=progress,
                          max_evaluations=int(limit) if limit else None)
print(f"{result['status']} ({result['message']}): J {result['J_initial']:.6g} -> {result['J_final']:.6g} (model)")
final = dict(zip(names, result["theta_final"]))

# ---- back into the document ------------------------------------------------------------------
for name in ("r1", "r2"):
    sheet.set(cells[name], repr(final[name] * 1000))
doc.recompute()
if not funnel.Shape.isValid():
    raise RuntimeError("the optimised funnel solid is not valid")
_, _, r1_doc, r2_doc, _ = document_surface()
doc.saveAs(os.path.join(OUT, "funnel_optimized.FCStd"))
step = os.path.join(OUT, "funnel_optimized.step")
funnel.Shape.exportStep(step)

reread = Part.Shape()
reread.read(step)
valid = reread.isValid() and len(reread.Solids) == 1
summary = {
    "initial_mm": {"r1": r1 * 1000, "r2": r2 * 1000},
    "final_mm": {"r1": r1_doc * 1000, "r2": r2_doc * 1000},
    "final_m": final,
    "J_initial": result["J_initial"],
    "J_final": result["J_final"],
    "status": result["status"],
    "sph": result["sph"],
    "step_valid_single_solid": valid,
    "step_volume_mm3": reread.Volume,
}
with open(os.path.join(OUT, "result.json"), "w") as f:
    json.dump(summary, f, indent=2)
print(f"r1 {r1 * 1000:.2f} -> {r1_doc * 1000:.2f} mm, r2 {r2 * 1000:.2f} -> {r2_doc * 1000:.2f} mm; "
      f"STEP {'one valid solid' if valid else 'NOT one valid solid'}; wrote {OUT}")
if not valid:
    raise RuntimeError(f"{step} does not read back as one valid solid")
