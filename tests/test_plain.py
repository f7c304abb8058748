"""The plain-data codec and the protocol between the grader and its sandbox.

``decode(encode(x))`` gives back ``x`` bit for bit, and anything ``encode`` could not have made, or any
message cut short or oversized, raises the one exception type, ``ProtocolError``: a reply forged by a
student's code ends that exercise only, never the grader.
"""

from __future__ import annotations

import json
import os
import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from l12sandbox import plain
from l12sandbox.protocol import Job, ProtocolError, Report, read_message, write_message

scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**99), max_value=10**99),
    st.floats(allow_nan=True, allow_infinity=True),
    st.complex_numbers(allow_nan=True, allow_infinity=True),
    st.text(max_size=50),
)
dtypes = st.sampled_from(["<f8", "<f4", "<i8", "<i4", "|u1", "|b1", "<c16", ">f8"])
arrays = dtypes.flatmap(lambda dtype: hnp.arrays(np.dtype(dtype), hnp.array_shapes(min_dims=0, max_dims=3)))
numpy_scalars = st.sampled_from([np.float64, np.float32, np.int64, np.int8, np.bool_, np.complex128]).flatmap(
    lambda kind: hnp.from_dtype(np.dtype(kind)).map(kind)
)
values = st.recursive(
    st.one_of(scalars, arrays, numpy_scalars),
    lambda inner: st.one_of(
        st.lists(inner, max_size=4),
        st.lists(inner, max_size=4).map(tuple),
        st.dictionaries(st.text(max_size=8), inner, max_size=4),
    ),
    max_leaves=12,
)


def _same(a, b) -> bool:
    """The same value of the same type, floats and arrays bit for bit."""
    if type(a) is not type(b):
        return False
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    if isinstance(a, np.generic):
        return a.dtype == b.dtype and a.tobytes() == b.tobytes()
    if isinstance(a, float):
        return struct.pack("<d", a) == struct.pack("<d", b)
    if isinstance(a, complex):
        return _same(a.real, b.real) and _same(a.imag, b.imag)
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    return a == b


@settings(max_examples=300, deadline=None)
@given(values)
@pytest.mark.slow
def test_decode_of_encode_is_the_value_bit_for_bit(value):
    wire = json.loads(json.dumps(plain.encode(value)))  # as it crosses the pipe
    assert _same(plain.decode(wire), value)


def _garble(data, draw):
    """One change to encoded data that encode could not have made."""
    if isinstance(data, dict) and data:
        key = draw(st.sampled_from(sorted(data)))
        choice = draw(st.integers(0, 3))
        changed = dict(data)
        if choice == 0:
            changed[key] = draw(st.one_of(st.integers(), st.text(max_size=3), st.none(), st.lists(st.none())))
        elif choice == 1:
            changed["extra"] = 1
        elif choice == 2:
            del changed[key]
        else:
            changed[key] = _garble(data[key], draw) if isinstance(data[key], dict | list) else [data[key]]
        return changed
    if isinstance(data, list) and data:
        index = draw(st.integers(0, len(data) - 1))
        return data[:index] + [_garble(data[index], draw)] + data[index + 1 :]
    return {"nonsense": data}


@settings(max_examples=300, deadline=None)
@given(values.filter(lambda v: v is not None and type(v) is not bool), st.data())
@pytest.mark.slow
def test_a_malformed_value_raises_protocol_error_and_nothing_else(value, data):
    wire = _garble(json.loads(json.dumps(plain.encode(value))), data.draw)
    try:
        decoded = plain.decode(wire)
    except ProtocolError:
        return
    # a change that happens to spell another valid value (a list item turned None, say) decodes to it
    assert not _same(decoded, value) or wire == plain.encode(value)


@pytest.mark.parametrize(
    "forged",
    [
        {"scalar": "", "dtype": "<f8"},  # the empty scalar that once took down the next student
        {"scalar": "AAAAAAAAAAA=", "dtype": "<O"},
        {"array": "AAAA", "dtype": "<f8", "shape": [1], "matrix": False},
        {"array": "", "dtype": "<f8", "shape": [100000, 100000], "matrix": False},
        {"array": "AAAAAAAAAAA=", "dtype": "<f8", "shape": [-1], "matrix": False},
        {"array": "AAAAAAAAAAA=", "dtype": "<f8", "shape": [1], "matrix": True},
        {"str": "x" * (plain.MAX_TEXT + 1)},
        {"int": "9" * 200},
        {"float": "not hex"},
        {"complex": ["0x1p0"]},
        {"opaque": "T", "repr": "x" * 300},
        {
            "list": [
                {
                    "list": [
                        {"list": [{"list": [{"list": [{"list": [{"list": [{"list": [{"list": []}]}]}]}]}]}]}
                    ]
                }
            ]
        },
        {"dict": {"a": 1}},
        {"str": "a", "int": "1"},
        [1, 2],
        "text",
    ],
)
def test_forged_replies_raise_protocol_error(forged):
    with pytest.raises(ProtocolError):
        plain.decode(forged)


def test_messages_cut_short_or_oversized_raise_protocol_error():
    read, write = os.pipe()
    try:
        os.write(write, struct.pack("<I", 100) + b'{"a": 1')
        os.close(write)
        with pytest.raises(ProtocolError, match="ended before"):
            read_message(read)
    finally:
        os.close(read)
    read, write = os.pipe()
    try:
        os.write(write, struct.pack("<I", 10_000))
        with pytest.raises(ProtocolError, match="exceeds"):
            read_message(read, limit=100)
    finally:
        os.close(read)
        os.close(write)
    read, write = os.pipe()
    try:
        write_message(write, {"id": 3, "x": [1.5]})
        assert read_message(read) == {"id": 3, "x": [1.5]}
        os.write(write, struct.pack("<I", 3) + b"{{{")
        with pytest.raises(ProtocolError, match="not JSON"):
            read_message(read)
    finally:
        os.close(read)
        os.close(write)


def test_a_report_for_another_exercise_or_of_the_wrong_shape_is_refused():
    report = Report(id=4, status=0, wall=False, cpu=0.5, seconds=0.7)
    line = json.loads(report.to_line())
    assert Report.from_message(line, 4) == report
    with pytest.raises(ProtocolError, match="exercise 4, not 5"):
        Report.from_message(line, 5)
    for broken in (
        {**line, "status": "0"},
        {**line, "wall": 0},
        {k: v for k, v in line.items() if k != "cpu"},
        None,
    ):
        with pytest.raises(ProtocolError):
            Report.from_message(broken, 4)


def test_a_job_round_trips_and_a_malformed_one_is_refused():
    job = Job(
        id=1,
        setup="import numpy as np",
        cells=[["<c>", "x = 1"]],
        function="f",
        cpu=3,
        memory=1,
        processes=2,
        file_size=3,
    )
    assert Job.from_message(json.loads(json.dumps(job.to_message()))) == job
    for broken in ({**job.to_message(), "cells": [["only one"]]}, {**job.to_message(), "cpu": 1.5}, []):
        with pytest.raises(ProtocolError):
            Job.from_message(broken)
