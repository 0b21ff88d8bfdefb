"""What a researcher looks at: the paper's figures, a video of the walk, an offline HTML report.

`html.write_report(run_dir)` writes RUN_DIR/report/index.html; `video.write_video` renders a
walk offscreen; `figures` draws Figs. 5-7 and the contact and CoP figures; `viewer.view_walk`
replays a walk in MuJoCo's interactive viewer.
"""
