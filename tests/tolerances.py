"""Every numerical tolerance the tests use, named once.

Each section belongs to one area; add a constant here rather than a literal in a test.
Goals quoted from the issues are marked with the issue that set them.
"""

# --- dynamics (model, modes, sweeps) ---------------------------------------------------

# --- identification: FRF estimation and modal extraction -------------------------------

# --- identification: friction and mass -------------------------------------------------

# --- identification: model updating ----------------------------------------------------

# --- ingest and storage round trips ----------------------------------------------------
