"""``goop replay``: render a video and/or a figure from a JSON record written by ``goop rollout
--record``, without re-solving anything (the states, violations and overlays are in the record)."""

from __future__ import annotations

import argparse
from typing import Any

from goop.cli import UsageError
from goop.commands.common import add_render_flags, add_verbosity_flags, check_output_path, show_progress, summary_text

__all__ = ["add_parser", "run"]

EXAMPLES = """examples:
  goop rollout --scenario highway --policy all=lexibr --record out/highway.json
  goop replay out/highway.json --video out/replay.mp4 --plot out/replay.png
  goop replay out/highway.json --video out/replay.gif --quiet
"""


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "replay",
        help="render a video (.mp4/.gif) and/or a figure from a rollout record (.json)",
        description="Render a video and/or a trajectory figure from a rollout record, as 'goop rollout' would "
        "have, without re-running the policies. Prints the record's summary.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("record", metavar="RECORD", help="a record written by 'goop rollout --record PATH.json'")
    add_render_flags(p)
    add_verbosity_flags(p)
    p.set_defaults(run=run)
    return p


def run(args: argparse.Namespace) -> int:
    from goop.figures import FIGURE_SUFFIXES, save_trajectory_figure
    from goop_env.rollout import RolloutRecord
    from goop.video import VIDEO_SUFFIXES, render_record_video

    if not args.video and not args.plot:
        raise UsageError("nothing to do: give --video PATH (.mp4/.gif) and/or --plot PATH (.png)")
    video = check_output_path(args.video, "video", VIDEO_SUFFIXES) if args.video else None
    plot = check_output_path(args.plot, "figure", FIGURE_SUFFIXES) if args.plot else None
    if video is not None and plot is not None and video.resolve() == plot.resolve():
        raise UsageError(f"--video and --plot share one path {str(video)!r}")
    record = RolloutRecord.load(args.record)
    written = []
    if video is not None:
        frames = render_record_video(record, video, progress=show_progress(args))
        written.append(f"wrote {video} ({frames} frames at {1.0 / float(record.dt):g} frames/s)")
    if plot is not None:
        save_trajectory_figure(record, plot)
        written.append(f"wrote {plot}")
    print(summary_text(record))
    if not args.quiet:
        print("\n" + "\n".join(written))
    return 0
