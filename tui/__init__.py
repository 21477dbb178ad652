"""imitate's Textual terminal UI: reads the store, queues jobs and control requests, never imports the
engine."""
