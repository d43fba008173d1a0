"""What every service process wires on top of the platform: settings, logging, the live services' main."""
