#!/usr/bin/env python3
"""Writes a tiny Sweet Home 3D furniture library (a ZIP archive) for the sdf-samples CLI test:
a chair and a stool (boxes, OBJ), a lamp (a .3ds model, which surfsup does not read) and a licence."""
import sys
import zipfile


def box(a, b, c):
    v = "".join(f"v {(i & 1) * a} {(i >> 1 & 1) * b} {(i >> 2 & 1) * c}\n" for i in range(8))
    return v + "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n"


catalogue = (
    "# tiny\n"
    "name#1=Chair\ncreator#1=Test Maker\nmodel#1=/tiny/chair.obj\nwidth#1=40\ndepth#1=40\nheight#1=90\n"
    "name#2=Stool\nmodel#2=/tiny/stool.obj\nwidth#2=30\ndepth#2=30\nheight#2=45\n"
    "name#3=Lamp\nmodel#3=/tiny/lamp.3ds\nwidth#3=10\ndepth#3=10\nheight#3=10\n"
)
with zipfile.ZipFile(sys.argv[1], "w", zipfile.ZIP_DEFLATED) as z:
    z.writestr("PluginFurnitureCatalog.properties", catalogue)
    z.writestr("tiny/chair.obj", box(1, 2, 1))
    z.writestr("tiny/stool.obj", box(1, 1, 1))
    z.writestr("LICENSE.TXT", "LICENSE\n\nCreative Commons Zero (Public Domain)\nlicense:\n\nhttp://creativecommons.org/choose/zero/\n")
