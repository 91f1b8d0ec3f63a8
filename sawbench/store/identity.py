"""Which campaign a store belongs to.

A store records its campaign's id (``meta.campaign_id``, written when ``plan`` creates it;
older stores carry it in every record), and every open compares it with the
``campaign.yaml`` beside it: a store copied or linked from another campaign folder is
refused, so no record of one campaign is ever written into, or reported from, another's.
"""
from __future__ import annotations

import os
from pathlib import Path

from ..errors import StoreError

#: campaign.yaml's campaign_id by (path, inode, size, mtime): a store opened per request reads it once.
_IDS: dict[tuple, str | None] = {}


def campaign_id_of(folder: Path) -> str | None:
    """The campaign id ``folder/campaign.yaml`` states (None without a readable one: then there is
    nothing to compare with, and loading the campaign reports what is wrong with it)."""
    path = folder / "campaign.yaml"
    try:
        st = os.stat(path)
    except OSError:
        return None
    key = (str(path.resolve()), st.st_ino, st.st_size, st.st_mtime_ns)
    if key not in _IDS:
        from ..errors import SawbenchError
        from ..yamlio import load_yaml
        try:
            meta = load_yaml(path)[0]
        except SawbenchError:
            meta = None
        value = meta.get("campaign_id") if isinstance(meta, dict) else None
        if len(_IDS) > 64:
            _IDS.clear()
        _IDS[key] = str(value) if value is not None else None
    return _IDS[key]


def stored_campaign_id(conn) -> str | None:
    """The campaign id a store names: ``meta.campaign_id``, else the first record's."""
    row = conn.execute("SELECT value FROM meta WHERE key='campaign_id'").fetchone()
    if row is not None:
        return row[0]
    try:
        row = conn.execute("SELECT json_extract(payload, '$.campaign_id') FROM records "
                           "WHERE json_valid(payload) ORDER BY seq LIMIT 1").fetchone()
    except Exception:  # no JSON functions in this SQLite: nothing to compare
        return None
    return str(row[0]) if row and row[0] is not None else None


def check_campaign(path: Path, stored: str | None, expected: str | None) -> None:
    """Refuse a store whose campaign is not the folder's (``path``: the store file)."""
    if stored is None or expected is None or stored == expected:
        return
    link = " (store.sqlite is a link to " + os.path.realpath(path) + ")" if path.is_symlink() else ""
    raise StoreError(f"{path}: this store belongs to campaign {stored}, not to campaign {expected} of "
                     f"{path.parent / 'campaign.yaml'}{link}; was it copied or linked from another campaign "
                     "folder? Nothing was read or written: put the campaign's own store.sqlite back")
