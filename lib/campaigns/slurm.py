"""Campaign tables on a SLURM cluster: every name of lib.campaigns.slurmscripts, under the name
the drivers import."""
from lib.campaigns import slurmscripts as _scripts

globals().update({k: v for k, v in vars(_scripts).items() if not k.startswith("__")})
