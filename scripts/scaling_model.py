#!/usr/bin/env python3
"""Time per step of a D3Q19 f64 channel on P nodes, from the rates measured on this machine
and a named node and interconnect (docs/scaling.md explains every parameter).

Usage: python3 scripts/scaling_model.py            (prints the markdown tables of docs/scaling.md)
"""

# Measured here (docs/scaling.md, `conduit bench` and `mpirun -n 2 conduit bench`, 2026-12-18).
CORE_MLUPS_D3Q19 = 31.3  # one core, D3Q19 f64 128^3, in place: compute-bound
BANDWIDTH_FRACTION = 0.89  # D2Q9 f64 4096^2 on one core: 28.8 GB/s of a 32.4 GB/s copy
EXCHANGE_S_PER_BYTE_HERE = 3.3e-3 / (2 * 130 * 130 * 5 * 8)  # 128^3 slab, 2 faces out, 3.3 ms

# Assumed: one node of two AMD EPYC 7763 (128 cores, 512 GiB) and NVIDIA HDR InfiniBand.
NODE_CORES = 128
NODE_BANDWIDTH = 350e9  # B/s sustained (STREAM triad class for 16 DDR4-3200 channels)
NODE_MEMORY = 512 * 2**30
LINK_BANDWIDTH = 25e9  # B/s per direction (200 Gb/s HDR)
LINK_LATENCY = 1.0e-6  # s per message (MPI ping-pong class)

Q, CROSSING, BYTES = 19, 5, 8  # D3Q19 populations, those crossing a face, f64
BYTES_PER_UPDATE = 2 * Q * BYTES  # in place: read and write each population once
BYTES_PER_CELL = Q * BYTES  # in place: one lattice


def node_mlups():
    """Updates per second of one node: the cores' compute rate or the memory bandwidth."""
    compute = NODE_CORES * CORE_MLUPS_D3Q19 * 1e6
    memory = BANDWIDTH_FRACTION * NODE_BANDWIDTH / BYTES_PER_UPDATE
    return min(compute, memory)


def step_seconds(cells, nodes, per_byte=None, overlap=False):
    """Seconds per step on `nodes` cubic blocks; None where the lattice does not fit."""
    local = cells / nodes
    if local * BYTES_PER_CELL > NODE_MEMORY:
        return None
    rate = node_mlups()
    compute = local / rate
    if nodes == 1:
        return compute
    side = local ** (1 / 3)
    faces = 6 if nodes >= 8 else 2  # slabs below 8 nodes
    out_bytes = faces * side * side * CROSSING * BYTES
    if per_byte is None:
        exchange = faces * LINK_LATENCY + out_bytes / LINK_BANDWIDTH
    else:
        exchange = out_bytes * per_byte
    if overlap:
        boundary = faces * side * side / rate
        return max(compute - boundary, exchange) + boundary
    return compute + exchange


def table(per_byte, overlap):
    nodes = [1, 8, 64, 512, 1024]
    lines = [
        "| cells | " + " | ".join(f"{p} nodes" for p in nodes) + " |",
        "|---|" + "---|" * len(nodes),
    ]
    for cells in [1e9, 1e10, 1e11]:
        row = []
        base = None
        for p in nodes:
            t = step_seconds(cells, p, per_byte, overlap)
            if t is None:
                row.append("does not fit")
                continue
            ideal = (base * base_nodes / p) if base is not None else t
            if base is None:
                base, base_nodes = t, p
            row.append(f"{t * 1e3:.3g} ms ({100 * ideal / t:.0f}%)")
        lines.append(f"| {cells:.0e} | " + " | ".join(row) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    print(f"node rate: {node_mlups() / 1e6:.0f} MLUPS (D3Q19 f64, in place)\n")
    print("Interconnect-bound exchange, overlapped with the interior update:\n")
    print(table(None, True))
    print("\nInterconnect-bound exchange, not overlapped (lbm-mpi today):\n")
    print(table(None, False))
    print(
        f"\nThe exchange cost per byte measured here ({EXCHANGE_S_PER_BYTE_HERE * 1e9:.1f} ns/B, "
        "waiting included), not overlapped:\n"
    )
    print(table(EXCHANGE_S_PER_BYTE_HERE, False))
