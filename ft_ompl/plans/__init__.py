"""What every planning method shares: results, statuses, the certificate interface, recovery paths, the validator,
what a partial plan tolerates, a plan's trajectory, the checks of plan files and what run-time hooks speak."""
