"""Health checks: the web app's /healthz and the commands container health checks call."""
