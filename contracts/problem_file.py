"""The built Problem as a file: how the harness hands it to its isolated children.

A child (every MPI rank of it) used to rebuild its Problem from the spec; for the 1e6-dof
cantilever3d that is 7-8 s per rank of mesh generation and node maps, the same work the
harness had just done. Instead the harness writes the Problem it built (and validated)
once into the run's temporary folder and every rank maps that file into memory: the
arrays are read lazily, page by page, so a rank touches only the rows it indexes (rank 0
the cells it passes to dolfinx, every rank the nodal-field rows of its own nodes).

The form is pickle protocol 5 with the arrays out of band, each one raw and 64-byte
aligned after the pickled structure, mapped copy-on-write (an adapter that writes into a
Problem array changes only its own copy). The exact solution is left out: no solver
receives it (it is the harness's, for error norms), and a callable need not pickle. Only
the harness writes such a file, into a folder only it and its children use: unpickling
is trusted here as it is not for a Solution (which user code writes, read without pickles).
"""

from __future__ import annotations

import dataclasses
import json
import mmap
import pickle
import struct
from pathlib import Path

from femcheck.contracts.problem import Problem

MAGIC = b"femcheck-problem-1\n"
ALIGNMENT = 64  # bytes: every array starts on a cache line


def save_problem(path: str | Path, problem: Problem) -> None:
    """Write ``problem`` (without its exact solution) to ``path`` for ``load_problem``."""
    buffers: list[pickle.PickleBuffer] = []
    body = pickle.dumps(dataclasses.replace(problem, exact=None), protocol=5,
                        buffer_callback=buffers.append)
    raws = [buffer.raw() for buffer in buffers]
    header = json.dumps({"body": len(body), "buffers": [raw.nbytes for raw in raws]}).encode()
    with open(path, "wb") as stream:
        stream.write(MAGIC + struct.pack("<Q", len(header)) + header + body)
        for raw in raws:
            stream.write(b"\0" * (-stream.tell() % ALIGNMENT))
            stream.write(raw)


def load_problem(path: str | Path) -> Problem:
    """The Problem ``save_problem`` wrote, its arrays mapped from the file (copy-on-write).

    The mapping outlives the file's removal (the harness removes it after the solve).
    """
    with open(path, "rb") as stream:
        mapped = mmap.mmap(stream.fileno(), 0, access=mmap.ACCESS_COPY)
    view = memoryview(mapped)
    if bytes(view[: len(MAGIC)]) != MAGIC:
        raise ValueError(f"{path}: not a femcheck Problem file")
    offset = len(MAGIC) + 8
    (header_size,) = struct.unpack("<Q", view[len(MAGIC): offset])
    header = json.loads(bytes(view[offset: offset + header_size]))
    offset += header_size
    body = view[offset: offset + header["body"]]
    offset += header["body"]
    arrays = []
    for size in header["buffers"]:
        offset += -offset % ALIGNMENT
        arrays.append(view[offset: offset + size])
        offset += size
    problem = pickle.loads(body, buffers=arrays)
    if not isinstance(problem, Problem):
        raise ValueError(f"{path}: holds a {type(problem).__name__}, not a Problem")
    return problem


__all__ = ["load_problem", "save_problem"]
