#!/bin/sh
# idle.sh CMD [ARGS...]: runs CMD at the lowest CPU priority, so that a fuzz campaign takes only
# the cycles nobody else wants. nice 19 alone is not enough where the kernel groups processes by
# session (sched_autogroup_enabled = 1, the default here): then nice only ranks a process inside
# its own session's group, and the group competes at nice 0 with every other session's. CMD
# therefore runs in a new session (setsid) whose group is set to nice 19 as well.
# Exits with CMD's status.
exec setsid -w sh -c 'echo 19 > /proc/self/autogroup 2>/dev/null; exec nice -n 19 "$@"' idle "$@"
