"""The report stage: report.json (json_report), the HTML page (html_report, plots, templates/),
the terminal table (terminal) and the report schema (schema/)."""
