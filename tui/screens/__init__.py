"""The TUI's screens: Jobs (home), Job, Compare, Trajectories, and the Submit/Export/Help/Confirm dialogs."""
