"""GearWatch service layer: CLI, REST API, storage, jobs. Imports simulator/ and diagnostics/."""
