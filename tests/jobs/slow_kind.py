"""The fault tests' job kinds as a plugin (``DDFS_JOB_PLUGINS=tests.jobs.slow_kind``): servers
and workers started by the tests import this module, which registers them for the process."""

from tests.jobs.fault_kinds import register_all

register_all()
