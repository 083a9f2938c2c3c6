"""Writers at the edge: tables, JSON, plots and reports."""
