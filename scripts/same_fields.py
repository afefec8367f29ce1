#!/usr/bin/env python3
"""Checks that a run whose fields were written per rank holds the whole run's fields.

Usage: python3 scripts/same_fields.py WHOLE_DIR PIECES_DIR

WHOLE_DIR: a run with `run.field_files = "whole"` (one `.vti` per frame); PIECES_DIR: the same
scene with `run.field_files = "per-rank"` on any number of ranks (each frame a `.pvti` naming
one piece per rank). Needs the `vtk` and `numpy` packages. Every frame of every model's series
is opened with VTK's own readers (vtkXMLImageDataReader for the whole frame,
vtkXMLPImageDataReader, which assembles the pieces, for the other) and must have the same
extent, origin, spacing and every point array equal bit for bit; the series must list the same
frames at the same times. Exits 1 with the reason on the first difference.
"""

import json
import os
import sys
import xml.etree.ElementTree as ET

import numpy as np
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkIOXML import vtkXMLImageDataReader, vtkXMLPImageDataReader


def fail(message):
    print(f"same_fields: {message}", file=sys.stderr)
    sys.exit(1)


def read(reader_class, path):
    reader = reader_class()
    if not reader.CanReadFile(path):
        fail(f"{path}: VTK's {reader_class.__name__} cannot read it")
    reader.SetFileName(path)
    reader.Update()
    return reader.GetOutput()


def series(out, model):
    pvd = os.path.join(out, "fields", f"{model}.pvd")
    sets = ET.parse(pvd).getroot().findall("./Collection/DataSet")
    return [(float(d.get("timestep")), d.get("file")) for d in sets if d.get("part") == "0"]


def main():
    if len(sys.argv) != 3:
        fail("usage: same_fields.py WHOLE_DIR PIECES_DIR")
    whole, pieces = sys.argv[1:]
    with open(os.path.join(whole, "summary.json")) as f:
        models = json.load(f)["models"]
    compared = 0
    for model in models:
        a, b = series(whole, model), series(pieces, model)
        if [t for t, _ in a] != [t for t, _ in b]:
            fail(f"{model}: the series' times differ")
        for (t, fa), (_, fb) in zip(a, b):
            if not fa.endswith(".vti") or not fb.endswith(".pvti"):
                fail(f"{model}, t = {t} s: expected a .vti and a .pvti, got {fa} and {fb}")
            ia = read(vtkXMLImageDataReader, os.path.join(whole, "fields", fa))
            ib = read(vtkXMLPImageDataReader, os.path.join(pieces, "fields", fb))
            for what in ("GetExtent", "GetOrigin", "GetSpacing"):
                if getattr(ia, what)() != getattr(ib, what)():
                    fail(f"{fb}: {what[3:].lower()} {getattr(ib, what)()} differs from {fa}'s {getattr(ia, what)()}")
            pa, pb = ia.GetPointData(), ib.GetPointData()
            if pa.GetNumberOfArrays() != pb.GetNumberOfArrays():
                fail(f"{fb}: {pb.GetNumberOfArrays()} arrays, {fa} {pa.GetNumberOfArrays()}")
            for k in range(pa.GetNumberOfArrays()):
                name = pa.GetArrayName(k)
                if pb.GetArray(name) is None:
                    fail(f"{fb}: no array {name}")
                va, vb = vtk_to_numpy(pa.GetArray(name)), vtk_to_numpy(pb.GetArray(name))
                if va.dtype != vb.dtype or va.shape != vb.shape:
                    fail(f"{fb}: {name} is {vb.dtype} {vb.shape}, {fa}'s {va.dtype} {va.shape}")
                if va.tobytes() != vb.tobytes():
                    differ = int(np.count_nonzero(np.any((va != vb).reshape(len(va), -1), axis=1)))
                    fail(f"{fb}: {name} differs from {fa}'s at {differ} points")
            pieces_named = ET.parse(os.path.join(pieces, "fields", fb)).getroot().findall("./PImageData/Piece")
            compared += 1
        print(f"{model}: {len(a)} frames, each assembled from {len(pieces_named)} pieces by VTK, equal to the whole frames")
    if compared == 0:
        fail("no frames to compare")


if __name__ == "__main__":
    main()
