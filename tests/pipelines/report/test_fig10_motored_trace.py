"""Fig. 10's motored reference: the motored measurement recorded nearest the OP's speed."""

from __future__ import annotations

import polars as pl

from pipelines.report.figure_inputs import nearest_motored_trace


def _motored(name: str, speed_rpm: float, n: int = 3) -> pl.DataFrame:
    return pl.DataFrame(
        {
            "measurement": [name] * n,
            "op": [None] * n,
            "fuel": [None] * n,
            "speed_rpm": [speed_rpm] * n,
            "crank_deg": [float(k) for k in range(n)],
            "pressure_bar": [1.0 + k for k in range(n)],
            "hrr_j_per_deg": [0.0] * n,
        },
        schema_overrides={"op": pl.String, "fuel": pl.String},
    )


def test_the_nearest_speed_is_chosen_and_labelled_with_the_op() -> None:
    motored = pl.concat([_motored("motored_1315", 1315.0), _motored("motored_2280", 2280.0)])
    low = nearest_motored_trace(motored, 1690.0, "p3")
    assert low["measurement"].unique().to_list() == ["motored_1315"]
    assert low["op"].to_list() == ["p3"] * 3
    assert low["crank_deg"].to_list() == [0.0, 1.0, 2.0]  # every row of it, in its order
    high = nearest_motored_trace(motored, 2000.0, "p7")
    assert high["measurement"].unique().to_list() == ["motored_2280"]
    assert high["op"].unique().to_list() == ["p7"]
