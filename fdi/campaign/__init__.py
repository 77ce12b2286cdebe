"""Campaigns on dask.distributed: the spec and its draws, one task on its worker, the
Parquet store and resume, the report with confidence intervals, and its figures. Only
this package imports dask and pyarrow for campaigns, and only when used.
"""
