"""Campaign tables on a SLURM cluster: the one name the drivers import. The scripts, time
limits and plan of a submission are lib.campaigns.slurmscripts (how a task stops, checkpoints
and requeues is said there), the queue and the submission record lib.campaigns.slurmqueue,
the rows' status lib.campaigns.slurmstatus, the schedule on N cores lib.campaigns.estimate."""
from lib.campaigns.slurmqueue import *  # noqa: F401,F403
from lib.campaigns.slurmscripts import *  # noqa: F401,F403
from lib.campaigns.slurmstatus import *  # noqa: F401,F403
from lib.campaigns.estimate import critical_chain, wall_time  # noqa: F401
from lib.run.runcontrol import STOP_MARK  # noqa: F401
