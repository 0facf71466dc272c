"""Text exports as instruments and lab tools write them, each with the values its author meant.

The shapes are those of the exports a new user could not import (issue notes in the project's
history): a header-less Hz / Re / Im FRF table at 1 Hz lines, a raw impact record behind a
10-line vendor preamble, a swept-sine record whose column names sit on a ``#`` comment line,
a friction run in UTF-8 with a byte-order mark and a repeated column name, a German export with
decimal commas and semicolons, and a CSV with Windows line ends whose carriage return falls on
the last byte of the 1 MiB head the importer reads first. The numbers are synthesised from known
systems and written with a fixed number of digits; ``Export.columns`` holds the values as
written (what a reader must return, before unit conversion), ``Export.si`` the same in SI.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

HEAD_BYTES = 1 << 20


@dataclass(frozen=True)
class Export:
    """One export file: its name and bytes, the kind it is meant for, and what it holds."""

    name: str
    content: bytes
    kind: str
    #: channel name after import -> values in SI
    si: dict[str, np.ndarray]
    #: what the user changes in the import step (column position -> new name), beyond the kind
    rename: dict[int, str] = field(default_factory=dict)
    sample_rate: float | None = None


def _two_dof_receptance(f_hz: np.ndarray) -> np.ndarray:
    """A 2-DOF chain (m = 2 kg, 1 kg; k = 4e5, 2e5 N/m; 1 % proportional damping): H11 in m/N."""
    w = 2 * np.pi * f_hz
    m = np.diag([2.0, 1.0])
    k = np.array([[6e5, -2e5], [-2e5, 2e5]])
    c = 1e-5 * k
    return np.array([np.linalg.solve(k - wi**2 * m + 1j * wi * c, [1.0, 0.0])[0] for wi in w])


def headerless_frf() -> Export:
    f = np.arange(0.0, 1001.0)
    h = _two_dof_receptance(f)
    rows = "".join(f"{a:.1f}\t{b:.6e}\t{c:.6e}\n" for a, b, c in zip(f, h.real, h.imag))
    text = rows.encode()
    values = np.loadtxt(rows.splitlines())
    return Export("roving_hammer_H11.txt", text, "frf",
                  {"frequency": values[:, 0], "H_re": values[:, 1], "H_im": values[:, 2]})


def impact_behind_preamble() -> Export:
    fs = 25_600.0
    n = 4096
    t = np.arange(n) / fs
    force = 250.0 * np.exp(-(((t - 0.002) / 2.5e-4) ** 2))
    acc = 40.0 * np.exp(-30 * t) * np.sin(2 * np.pi * 180.0 * t) * (t > 0.002)
    preamble = ("Vendor: Dytran Impulse Analyzer\nFirmware: 4.12.0\nSerial number: 7711-A\nOperator: L. Marek\n"
                "Date: 2024-03-14 10:22:31\nTest: roving hammer, point 3\nSample rate: 25600 Hz\nTrigger: force > 5 N, pretrigger 50\n"
                "Channels: 2\nComment: tip 084A14, steel\n")
    body = "".join(f"{a:.7f}\t{b:.4f}\t{c:.5f}\n" for a, b, c in zip(t, force, acc))
    text = preamble + "Time (s)\tForce (N)\tAcc (m/s^2)\n" + body
    values = np.loadtxt(body.splitlines())
    return Export("impact_point3.txt", text.encode(), "hammer",
                  {"time": values[:, 0], "force": values[:, 1], "Acc": values[:, 2]}, sample_rate=fs)


def hash_header_sweep() -> Export:
    fs = 200.0
    n = 6000
    t = np.arange(n) / fs
    u = np.sin(2 * np.pi * (0.5 * t + 0.05 * t**2))
    y = 1e-4 * np.sin(2 * np.pi * (0.5 * t + 0.05 * t**2) - 0.3)
    body = "".join(f"{a:10.4f} {b:12.6f} {c:14.6e}\n" for a, b, c in zip(t, u, y))
    text = "# slow swept sine, 0.5-60 Hz, shaker on y1\n# exported 2024-02-02\n# t u_y1 acc_c1_y\n" + body
    values = np.loadtxt(body.splitlines())
    return Export("slow_sweep.dat", text.encode(), "sweep_sine",
                  {"time": values[:, 0], "u_y1": values[:, 1], "acc_c1_y": values[:, 2]}, sample_rate=fs)


def bom_friction_run() -> Export:
    fs = 100.0
    n = 1200
    t = np.arange(n) / fs
    v = 0.02 * np.sign(np.sin(2 * np.pi * 0.25 * t)) * (1 - np.exp(-5 * (t % 2.0)))
    f1 = 35.0 * np.sign(v) + 400.0 * v
    f2 = f1 + 0.4
    body = "".join(f"{a:.2f},y1,{b * 1e3:.4f},{c:.3f},{d:.3f}\n" for a, b, c, d in zip(t, v, f1, f2))
    text = "\ufeffTimestamp [s],Axis,Velocity [mm/s],Force [N],Force [N]\r\n" + body.replace("\n", "\r\n")
    cells = [row.split(",") for row in body.splitlines()]
    col = lambda j: np.array([float(r[j]) for r in cells])  # noqa: E731
    return Export("friction_run_07.csv", text.encode("utf-8"), "friction",
                  {"time": col(0), "axis": np.ones(n), "velocity": col(2) * 1e-3, "force": col(3), "Force#2": col(4)},
                  sample_rate=fs)


def decimal_comma_hammer() -> Export:
    fs = 10_240.0
    n = 2048
    t = np.arange(n) / fs
    kraft = 120.0 * np.exp(-(((t - 0.01) / 3e-4) ** 2))
    acc = 0.8 * np.exp(-60 * t) * np.sin(2 * np.pi * 95.0 * t)
    body = "".join(f"{a:.6f};{b:.3f};{c:.5f}\n".replace(".", ",") for a, b, c in zip(t, kraft, acc))
    text = "Zeit [s];Kraft [N];Beschleunigung [m/s²]\n" + body
    values = np.loadtxt(body.replace(",", ".").splitlines(), delimiter=";")
    return Export("Messung_Hammer_03.csv", text.encode("cp1252"), "hammer",
                  {"time": values[:, 0], "force": values[:, 1], "Beschleunigung": values[:, 2]}, sample_rate=fs)


def crlf_across_the_head() -> Export:
    """A sweep record over 1 MiB whose line end's CR is the head's last byte (its LF the next)."""
    fs = 5000.0
    header = "time [s],u1 [V],y1 [m]\r\n"
    lines, size, k = [header], len(header), 0
    while True:
        line = f"{k / fs:.6f},{np.sin(k * 0.01):.6f},{1e-6 * np.cos(k * 0.01):.6e}\r\n"
        if size + 2 * len(line) < HEAD_BYTES:
            lines.append(line)
            size += len(line)
            k += 1
            continue
        # the last line of the head, its time padded with trailing zeros (the same number) so
        # that its CR is byte HEAD_BYTES - 1 (0-based) and its LF the first byte beyond
        pad = HEAD_BYTES + 1 - size - len(line)
        lines.append(line.replace(",", "0" * pad + ",", 1))
        break
    for j in range(k + 1, k + 2000):
        lines.append(f"{j / fs:.6f},{np.sin(j * 0.01):.6f},{1e-6 * np.cos(j * 0.01):.6e}\r\n")
    data = "".join(lines).encode()
    assert data[HEAD_BYTES - 1: HEAD_BYTES + 1] == b"\r\n", "the CR must be the head's last byte"
    values = np.loadtxt([ln for ln in data.decode().splitlines()[1:]], delimiter=",")
    return Export("sweep_crlf.csv", data, "sweep_sine", {"time": values[:, 0], "u1": values[:, 1], "y1": values[:, 2]},
                  sample_rate=fs)


def all_exports() -> list[Export]:
    return [headerless_frf(), impact_behind_preamble(), hash_header_sweep(), bom_friction_run(), decimal_comma_hammer(),
            crlf_across_the_head()]
