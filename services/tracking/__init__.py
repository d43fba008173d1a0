"""The tracking service: owns live sessions and runs decode -> landmarks -> track (-> translate)
for each. `python -m services.tracking`."""
