"""From a Cartesian trajectory to a joint trajectory (needs ``pip install 'keytraj[robot]'``)."""
