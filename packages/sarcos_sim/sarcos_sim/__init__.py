"""sarcos_sim."""
