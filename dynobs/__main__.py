"""``python -m dynobs`` is ``python -m dynobs.run``."""

from dynobs.run import main

main()
