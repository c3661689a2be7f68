from paperpbd.cli.main import main

raise SystemExit(main())
