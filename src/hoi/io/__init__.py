"""File formats shared by the stages: Parquet tables with a schema version, JSON summaries, atomic writes."""

from hoi.io.atomic import atomic_path, read_json, write_bytes, write_json
from hoi.io.tables import SchemaError, fixed_list_array, read_table, table_metadata, write_table

__all__ = [
    "SchemaError",
    "atomic_path",
    "fixed_list_array",
    "read_json",
    "read_table",
    "table_metadata",
    "write_bytes",
    "write_json",
    "write_table",
]
