from rbcsph.cli import main

raise SystemExit(main())
