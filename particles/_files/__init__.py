"""File formats of the run layer: netCDF groups, CF metadata, integrity checks. Private."""
