"""What every service shares: settings (one class per service, cached getters) and logging."""
