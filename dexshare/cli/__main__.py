from dexshare.cli import main

main()
