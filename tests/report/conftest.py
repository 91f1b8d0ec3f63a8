from pathlib import Path

import pandas as pd
import pytest

GOLDEN = Path(__file__).resolve().parent / "golden" / "records.csv"


def load_golden() -> pd.DataFrame:
    return pd.read_csv(GOLDEN, dtype={"direction": str, "trial_id": str})


@pytest.fixture
def golden() -> pd.DataFrame:
    return load_golden()


def report_soup(html: str):
    """report.html parsed, with its <wbr> line-break hints removed (they split words in get_text)."""
    from bs4 import BeautifulSoup

    soup = BeautifulSoup(html, "html.parser")
    for tag in soup.find_all("wbr"):
        tag.decompose()
    soup.smooth()
    return soup
