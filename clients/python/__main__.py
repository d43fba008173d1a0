from clients.python.cli import main

raise SystemExit(main())
