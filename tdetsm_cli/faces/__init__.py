"""What a user sees: the command line, the console tables, the figures and their colours, the 3-D
replay and the report page.

Here: cli, plots, replay, report, reportcontent, reportpage, style, viewer.
"""
