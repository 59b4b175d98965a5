"""Writes the corpus of malformed rig logs in tests/data/hostile/ (run this file to regenerate).

Each entry is (file name, bytes, words the one-line error must contain)."""

from __future__ import annotations

import io
import sys
from pathlib import Path

import numpy as np
import scipy.io

HERE = Path(__file__).resolve().parent / "data" / "hostile"
HEADER = "time,u_m,u_t,psi,phi\n"


def _rows(n: int = 300, psi=lambda k: 0.1 * np.sin(k / 20), sep: str = ",", dt: float = 0.01) -> str:
    return "".join(f"{k * dt:.4f}{sep}0.5{sep}0{sep}{psi(k):.6f}{sep}0\n" for k in range(n))


def _mat(**variables: object) -> bytes:
    buf = io.BytesIO()
    scipy.io.savemat(buf, variables)
    return buf.getvalue()


def _good_csv() -> str:
    return HEADER + _rows()


def corpus() -> list[tuple[str, bytes, str]]:
    good = _good_csv()
    lines = good.splitlines(keepends=True)
    return [
        ("empty.csv", b"", "empty"),
        ("header_only.csv", HEADER.encode(), "no data rows"),
        ("truncated.csv", good[: len(good) // 2 - 7].encode(), "field(s)"),
        ("binary_garbage.csv", bytes(range(256)) * 40, "binary"),
        ("wrong_delimiter.csv", ("time|u_m|u_t|psi|phi\n" + _rows(sep="|")).encode(), "no delimiter"),
        ("missing_column.csv", ("time,u_m,u_t,psi\n" + "".join(
            f"{k*0.01:.4f},0.5,0,0\n" for k in range(300))).encode(), "phi"),
        ("non_numeric.csv", (HEADER + "".join(lines[1:100]) + "0.99,0.5,0,abc,0\n" + "".join(lines[101:])).encode(),
         "non-numeric"),
        ("nan_in_middle.csv", (HEADER + "".join(lines[1:150]) + "1.49,0.5,0,nan,0\n" + "".join(lines[151:])).encode(),
         "NaN"),
        ("inf_value.csv", (HEADER + "".join(lines[1:150]) + "1.49,0.5,0,0,inf\n" + "".join(lines[151:])).encode(),
         "Inf"),
        ("duplicated_timestamps.csv", (HEADER + "".join(lines[1:51]) + lines[50] + "".join(lines[52:])).encode(),
         "duplicated timestamp"),
        ("time_backwards.csv", (HEADER + "".join(lines[1:60]) + "0.3000,0.5,0,0,0\n" + "".join(lines[61:])).encode(),
         "not strictly increasing"),
        ("gap_in_time.csv", (HEADER + _rows(150) + "".join(
            f"{3.0 + k * 0.01:.4f},0.5,0,0,0\n" for k in range(150))).encode(), "gap"),
        ("too_short.csv", (HEADER + _rows(50)).encode(), "too short"),
        ("degrees_labelled_rad.csv", (HEADER + _rows(psi=lambda k: 40 * np.sin(k / 20))).encode(), "degrees"),
        ("unknown_unit.csv", ("time,u_m,u_t,psi[furlong],phi\n" + _rows()).encode(), "unit"),
        ("unicode_header.csv", ("time,u_m,u_t,ψ,phi\n" + _rows()).encode(), "psi"),
        ("utf16.csv", good.encode("utf-16"), "UTF-16"),
        ("decimal_comma.csv", (HEADER.replace(",", ";") + "".join(
            f"{k*0.01:.4f};0,5;0;0;0\n".replace(".", ",") for k in range(300))).encode(), "decimal comma"),
        ("blank_line_inside.csv", (HEADER + "".join(lines[1:100]) + "\n" + "".join(lines[100:])).encode(), "blank line"),
        ("not_a_mat.mat", b"MATLAB 5.0 MAT-file, but then nothing useful" + bytes(100), "not a valid MATLAB"),
        ("mat_no_mapping.mat", _mat(foo=np.zeros((300, 3))), "column_map"),
        ("mat_too_short.mat", _mat(time=np.arange(10) * 0.01, u_m=np.zeros(10), u_t=np.zeros(10),
                                   psi=np.zeros(10), phi=np.zeros(10)), "too short"),
        ("mat_nan.mat", _mat(time=np.arange(300) * 0.01, u_m=np.zeros(300), u_t=np.zeros(300),
                             psi=np.where(np.arange(300) == 99, np.nan, 0.0), phi=np.zeros(300)), "NaN"),
    ]


def write() -> None:
    HERE.mkdir(parents=True, exist_ok=True)
    for name, data, _ in corpus():
        (HERE / name).write_bytes(data)


if __name__ == "__main__":
    write()
    sys.exit(0)
