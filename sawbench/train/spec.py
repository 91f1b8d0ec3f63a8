"""The controller spec of a trained policy: the environment's template, the ONNX file, its memory.

``controller.yaml`` is a generic policy spec (:mod:`sawbench.sim.adapters.policy_spec`,
``kind: policy``): the environment's :meth:`controller_spec_template` (joints, default pose,
gains, rate, action mapping, observation terms: the environment's observation and action
are this spec's), plus ``policy: policy.onnx`` (relative paths in a spec are relative to
the spec's folder, so the folder can be moved whole) and the ``recurrent`` section that
zeroes the LSTM's hidden and cell states at the start of every trial and feeds them back at
every call.
"""
from __future__ import annotations

from pathlib import Path

import yaml

from ..sim.adapters.policy_spec import PolicySpec
from ..yamlio import load_yaml, validate_document
from .export import HIDDEN_STATE

#: File names inside the training output folder.
POLICY_FILE = "policy.onnx"
SPEC_FILE = "controller.yaml"


def controller_spec(template: dict, shape: list[int], description: str, version: str) -> dict:
    """The spec document: ``template`` with the policy file, the hidden state and a description."""
    spec = {k: v for k, v in template.items() if k not in ("policy", "recurrent")}
    spec["kind"] = "policy"
    spec["description"] = description
    spec["version"] = version
    spec["policy"] = POLICY_FILE
    spec["format"] = "onnx"
    spec["recurrent"] = {"reset": "hidden_state",
                         "hidden_state": [{"input": i, "output": o, "shape": list(shape)} for i, o in HIDDEN_STATE]}
    order = ["kind", "description", "version", "policy", "format"]
    return {**{k: spec[k] for k in order}, **{k: v for k, v in spec.items() if k not in order}}


def write_controller_spec(path: Path, spec: dict, header: str) -> Path:
    """Write ``spec`` as YAML after ``header`` (comment lines) and check it as ``simulate`` will."""
    lines = "".join(f"# {line}\n" for line in header.splitlines())
    path.write_text(lines + yaml.safe_dump(_plain(spec), sort_keys=False, width=120), encoding="utf-8")
    check_controller_spec(path)
    return path


def check_controller_spec(path: Path) -> PolicySpec:
    """Validate a controller spec file (file/line/field errors as ``ValidationError``)."""
    data, lines = load_yaml(path)
    return validate_document(PolicySpec, data, str(path), lines, "policy spec")


def _plain(value):
    """Lists, dicts, floats and ints only (NumPy and tuples become plain YAML)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "tolist"):
        return _plain(value.tolist())
    if isinstance(value, bool) or value is None or isinstance(value, (int, str)):
        return value
    if isinstance(value, float):
        return float(value)
    return value
