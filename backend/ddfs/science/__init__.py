"""The science core: pure numerics (numpy, scipy). No web, database, job engine or plotting imports;
a test enforces it (see pyproject.toml, [tool.importlinter])."""
