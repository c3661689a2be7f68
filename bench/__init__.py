"""paperpbd benchmark suite: cases, methods, runner, report (not collected by pytest)."""
