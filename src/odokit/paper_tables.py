"""Deprecated old path ``odokit.paper_tables`` (see :mod:`odokit._deprecated`)."""

from odokit._deprecated import forward

__getattr__ = forward(
    __name__,
    {
        "QUANTITIES": "odokit.studies.paper_tables",
        "TableCell": "odokit.studies.paper_tables",
        "load_simul": "odokit.studies.paper_tables",
        "load_tables": "odokit.studies.paper_tables",
        "settings": "odokit.studies.paper_tables",
        "table_quantities": "odokit.studies.paper_tables",
        "theory_value": "odokit.studies.paper_tables",
    },
)
