import sys

from master.interrupt import exit_status, install

install()                              # Ctrl-C and SIGTERM: one way out, from the first line on
try:
    from master.cli import main
except KeyboardInterrupt as err:       # stopped while the program loads: nothing was started
    print("interrupted", file=sys.stderr)
    sys.exit(exit_status(err))

sys.exit(main())
