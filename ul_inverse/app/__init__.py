"""The applications: the ``ul-inverse`` command line, the demo, plots and animations of bags.

They sit on top of everything else (core, bag, loop, ros) and nothing imports them."""
