"""The robot's tests, and what several of them share."""

import re

#: A line of the robot's log on stderr (``--log-level``), as the commands write it.
LOG_LINE = re.compile(r"\d{4}-\d\d-\d\d \d\d:\d\d:\d\d,\d{3} ctxmem\.\S+ [A-Z]+: ")
