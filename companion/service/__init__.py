"""The onboard service (`service`), its configuration (`config`), its operator messages (`report`) and the demo (`demo`)."""
