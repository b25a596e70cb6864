"""Pictures of runs: mission plot, figures from datasets, MuJoCo renders."""
