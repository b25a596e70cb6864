"""The stress-test harness: grids, scenarios, simulation, metrics and report; packaged grids."""
