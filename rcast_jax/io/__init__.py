"""Layer 0.5: result files that never lose their provenance (CSV with header, JSON, figure metadata)."""
from rcast_jax.io.results import provenance, read_csv_rows, write_csv, write_json

__all__ = ["provenance", "read_csv_rows", "write_csv", "write_json"]
