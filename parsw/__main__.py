from parsw.cli import main

raise SystemExit(main())
