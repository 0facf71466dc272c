"""Export: what DDFS Lab stores and computes, in the files other tools open.

- :mod:`.uff`: FRFs as UFF 58 / 58b, mode tables as UFF 55 with the stage's corner geometry
  (UFF 15), its outline (UFF 82) and SI units (UFF 164), through pyuff;
- :mod:`.mat`: channels and results as MATLAB .mat, v5 (scipy.io) or v7.3 (HDF5, h5py);
- :mod:`.columnar`: channels and result tables as Apache Parquet or an Arrow IPC stream, units
  and metadata in the schema (pyarrow);
- :mod:`.dofs`: where a channel sits on the stage (node and direction of the UFF DOF).

The writers take arrays and plain data (never a database row): the services load what they
export and call them. They are the inverse of :mod:`ddfs.ingest`'s readers where one exists
(a .mat or UFF 58 file written here is read back by ``ddfs import`` with the same channels).
"""
