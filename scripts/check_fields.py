#!/usr/bin/env python3
"""Opens a conduit run's fields with VTK's own readers, as ParaView would, and checks them.

Usage: python3 scripts/check_fields.py OUT_DIR   (OUT_DIR: `conduit run --out OUT_DIR`)

Needs the `vtk` and `numpy` packages (`python3 -m pip install vtk numpy`). For each model's
`fields/<model>.pvd` series: the collection parses, starts at t = 0 and lists a field (part 0)
and the disks (part 1) at every time; every `.vti` opens with vtkXMLImageDataReader (a `.pvti`,
written with `run.field_files = "per-rank"`, with vtkXMLPImageDataReader, which assembles its
pieces) and holds
density (kg/m^3), pressure (Pa), velocity (m/s, 3 components), vorticity (1/s) and solid, all
finite and in SI ranges, with its TIME field equal to the collection's time; every `.vtp` opens
with vtkXMLPolyDataReader and holds one polygon per disk of the scene with its id, radius,
centre, velocity and angular velocity; in the resolved model the covered cells move with their
disk's rigid-body velocity. Exits 1 with the reason on the first failure.
"""

import json
import math
import os
import sys
import xml.etree.ElementTree as ET

import numpy as np
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkIOXML import vtkXMLImageDataReader, vtkXMLPImageDataReader, vtkXMLPolyDataReader


def fail(message):
    print(f"check_fields: {message}", file=sys.stderr)
    sys.exit(1)


def read(reader_class, path):
    reader = reader_class()
    if not reader.CanReadFile(path):
        fail(f"{path}: VTK's {reader_class.__name__} cannot read it")
    reader.SetFileName(path)
    reader.Update()
    return reader.GetOutput()


def array(data, name, components, where):
    a = data.GetArray(name)
    if a is None:
        fail(f"{where}: no array {name}")
    if a.GetNumberOfComponents() != components:
        fail(f"{where}: {name} has {a.GetNumberOfComponents()} components, not {components}")
    values = vtk_to_numpy(a)
    if not np.all(np.isfinite(values)):
        fail(f"{where}: {name} is not finite everywhere")
    return values


def time_of(data, where):
    t = data.GetFieldData().GetArray("TIME")
    if t is None:
        fail(f"{where}: no TIME field data")
    return t.GetValue(0)


def main():
    if len(sys.argv) != 2:
        fail("usage: check_fields.py OUT_DIR")
    out = sys.argv[1]
    with open(os.path.join(out, "summary.json")) as f:
        summary = json.load(f)
    scene = summary["scene"]
    rho0 = scene["fluid"]["density"]
    disks = scene["particles"]["disk"]
    length, height = scene["conduit"]["length"], scene["conduit"]["height"]
    largest_frame = 0
    frames, discs = {}, {}
    for model in summary["models"]:
        pvd = os.path.join(out, "fields", f"{model}.pvd")
        if not os.path.exists(pvd):
            fail(f"{pvd}: missing")
        root = ET.parse(pvd).getroot()
        if root.get("type") != "Collection":
            fail(f"{pvd}: not a VTK collection")
        sets = root.findall("./Collection/DataSet")
        times = sorted({float(d.get("timestep")) for d in sets})
        if not times or times[0] != 0.0:
            fail(f"{pvd}: the series does not start at t = 0 ({times[:1]})")
        for t in times:
            parts = sorted(int(d.get("part")) for d in sets if float(d.get("timestep")) == t)
            if parts != [0, 1]:
                fail(f"{pvd}: at t = {t} s the parts are {parts}, not a field and the disks")
        for d in sets:
            path = os.path.join(out, "fields", d.get("file"))
            t = float(d.get("timestep"))
            where = f"{path} (t = {t} s)"
            if d.get("part") == "0":
                if path.endswith(".pvti"):
                    image = read(vtkXMLPImageDataReader, path)
                    pieces = [os.path.join(os.path.dirname(path), p.get("Source"))
                              for p in ET.parse(path).getroot().findall("./PImageData/Piece")]
                    largest_frame = max(largest_frame, sum(os.path.getsize(p) for p in pieces))
                else:
                    largest_frame = max(largest_frame, os.path.getsize(path))
                    image = read(vtkXMLImageDataReader, path)
                if abs(time_of(image, where) - t) > 1e-12 * max(1.0, t):
                    fail(f"{where}: TIME {time_of(image, where)} differs from the series")
                n = image.GetNumberOfPoints()
                nx, ny, _ = image.GetDimensions()
                dx = image.GetSpacing()[0]
                if abs(nx * dx - length) > 1e-9 or abs(ny * dx - height) > 1e-9:
                    fail(f"{where}: {nx} x {ny} cells of {dx} m do not span the conduit")
                pd = image.GetPointData()
                density = array(pd, "density", 1, where)
                pressure = array(pd, "pressure", 1, where)
                velocity = array(pd, "velocity", 3, where)
                array(pd, "vorticity", 1, where)
                solid = array(pd, "solid", 1, where)
                if len(density) != n:
                    fail(f"{where}: {len(density)} densities for {n} points")
                if np.max(np.abs(density / rho0 - 1)) > 0.2:
                    fail(f"{where}: density leaves 0.8-1.2 rho0 (kg/m^3, rho0 = {rho0})")
                # p = c_s^2 (rho - rho0) wherever there is fluid; c_s^2 fitted, the residual
                # within the Float32 rounding of the density (a few ulp of rho0).
                fluid = solid == 0
                deviation = density[fluid].astype(float) - rho0
                p = pressure[fluid].astype(float)
                if np.any(deviation != 0):
                    cs2 = np.dot(p, deviation) / np.dot(deviation, deviation)
                    ulp = np.spacing(np.float32(rho0))
                    residual = np.max(np.abs(p - cs2 * deviation))
                    if cs2 <= 0 or residual > cs2 * 4 * ulp + 1e-4 * np.max(np.abs(p)):
                        fail(f"{where}: pressure is not c_s^2 (rho - rho0) in Pa (residual {residual} Pa)")
                if np.max(np.abs(velocity)) > 10.0:
                    fail(f"{where}: a velocity above 10 m/s is not in m/s")
                if solid.min() < 0 or solid.max() > len(disks):
                    fail(f"{where}: solid outside 0..{len(disks)}")
                frames[(model, t)] = (image, solid, velocity)
            else:
                poly = read(vtkXMLPolyDataReader, path)
                if abs(time_of(poly, where) - t) > 1e-12 * max(1.0, t):
                    fail(f"{where}: TIME differs from the series")
                if poly.GetNumberOfPolys() != len(disks):
                    fail(f"{where}: {poly.GetNumberOfPolys()} polygons for {len(disks)} disks")
                cd = poly.GetCellData()
                ids = array(cd, "id", 1, where)
                radius = array(cd, "radius", 1, where)
                centre = array(cd, "centre", 3, where)
                vel = array(cd, "velocity", 3, where)
                omega = array(cd, "angular_velocity", 1, where)
                for k, disk in enumerate(disks):
                    if ids[k] != k or abs(radius[k] - disk["radius"]) > 1e-12:
                        fail(f"{where}: disk {k} has id {ids[k]}, radius {radius[k]} m")
                discs[(model, t)] = (centre, vel, omega)
        print(f"{model}: {len(times)} frames from t = 0 to {times[-1]:.3f} s, read by VTK")
    # Covered cells of the resolved model move with their disk.
    checked = 0
    for (model, t), (image, solid, velocity) in frames.items():
        if model != "resolved":
            continue
        centre, vel, omega = discs[(model, t)]
        for i in np.nonzero(solid)[0][::37]:
            k = int(solid[i]) - 1
            x, y = image.GetPoint(int(i))[:2]
            rx, ry = x - centre[k][0], y - centre[k][1]
            rigid = (vel[k][0] - omega[k] * ry, vel[k][1] + omega[k] * rx)
            if math.hypot(velocity[i][0] - rigid[0], velocity[i][1] - rigid[1]) > 1e-5 + 1e-4 * math.hypot(*rigid):
                fail(f"resolved, t = {t} s: cell {i} of disk {k} moves at {velocity[i][:2]}, not {rigid}")
            checked += 1
    print(f"largest field frame: {largest_frame} bytes; {checked} covered cells move with their disk")


if __name__ == "__main__":
    main()
