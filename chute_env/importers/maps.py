"""The import map (``chute import-log --map FILE``): which actuator output drives which riser, and for a generic CSV
which column holds what. YAML, validated; an unknown key or a wrong type is an error naming the file and field.

    actuators:            # optional: riser k's output, its value pressurized (l = 0) and vented (l = 1)
      l1: {output: "output[0]", pressurized: 1000, vented: 2000}      # ULog actuator_outputs.output[0]
      l2: {output: C2, pressurized: 1000, vented: 2000}               # DataFlash RCOU.C2
      ...
    columns:              # generic CSV only
      time: t_s           # plus time_unit: s | ms | us | iso8601
      lat: lat
      lon: lon
      alt_msl: alt
      vn: vn              # optional: GPS velocity north/east/down (m/s)
      roll: roll          # optional, with angle_unit: rad | deg (also for p, q, r per second)
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, model_validator

from chute_env.params import _Frozen, validate_model
from chute_env.yamlio import load_yaml

MAX_MAP_BYTES = 1_000_000


class ActuatorSpec(_Frozen):
    output: str = Field(min_length=1, max_length=64)
    pressurized: float
    vented: float

    @model_validator(mode="after")
    def _span(self) -> ActuatorSpec:
        if self.pressurized == self.vented:
            raise ValueError(f"pressurized and vented are both {self.vented}: the span must not be empty")
        return self


class CsvColumns(_Frozen):
    time: str
    time_unit: Literal["s", "ms", "us", "iso8601"] = "s"
    lat: str
    lon: str
    alt_msl: str
    vn: str | None = None
    ve: str | None = None
    vd: str | None = None
    roll: str | None = None
    pitch: str | None = None
    yaw: str | None = None
    p: str | None = None
    q: str | None = None
    r: str | None = None
    ax: str | None = None  # the accelerometers' specific force, body {b} (FRD), m/s^2
    ay: str | None = None
    az: str | None = None
    angle_unit: Literal["rad", "deg"] = "rad"
    delimiter: str = Field(",", min_length=1, max_length=1)
    outputs: tuple[str, ...] = ()  # actuator output columns (filled from the map's actuators)

    def named_columns(self) -> dict[str, str]:
        """{field: CSV header name} of every column to read; actuator outputs as ``output:NAME``."""
        fields = ("time", "lat", "lon", "alt_msl", "vn", "ve", "vd", "roll", "pitch", "yaw", "p", "q", "r",
                  "ax", "ay", "az")
        out = {f: getattr(self, f) for f in fields if getattr(self, f) is not None}
        out |= {f"output:{name}": name for name in self.outputs}
        return out


class ImportMap(_Frozen):
    actuators: dict[Literal["l1", "l2", "l3", "l4"], ActuatorSpec] | None = None
    columns: CsvColumns | None = None

    @model_validator(mode="after")
    def _all_risers(self) -> ImportMap:
        if self.actuators is not None and len(self.actuators) != 4:
            raise ValueError(f"actuators: map all four risers l1..l4 (got {sorted(self.actuators)})")
        return self

    def csv_columns(self) -> CsvColumns | None:
        if self.columns is None:
            return None
        outputs = tuple(a.output for a in self.actuators.values()) if self.actuators else ()
        return self.columns.model_copy(update={"outputs": outputs})

    def actuator_dict(self) -> dict | None:
        return None if self.actuators is None else {k: v.model_dump() for k, v in sorted(self.actuators.items())}


def load_import_map(path: Path) -> ImportMap:
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"--map {path}: no such file")
    if path.stat().st_size > MAX_MAP_BYTES:
        raise ValueError(f"{path}: {path.stat().st_size:,} bytes; an import map is at most {MAX_MAP_BYTES:,}")
    data = load_yaml(path.read_text(encoding="utf-8"), source=str(path))
    return validate_model(ImportMap, data, source=str(path))
