from pathlib import Path

import pandas as pd
import pytest

GOLDEN = Path(__file__).resolve().parent / "golden" / "records.csv"


def load_golden() -> pd.DataFrame:
    return pd.read_csv(GOLDEN, dtype={"direction": str, "trial_id": str})


@pytest.fixture
def golden() -> pd.DataFrame:
    return load_golden()
