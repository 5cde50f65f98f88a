"""Studies: one per command; each runs the numerics, returns one result and writes it."""


def write_study(out_dir, command, result, *, method, settings=None, csv=None, figure=None,
                text=None) -> list:
    """Write <command>.csv (a DataFrame or (rows, columns)), .png and .json; the paths written."""
    from stzgran.io.output import OutputSet, csv_text, sidecar
    from stzgran.plotting.figures import add_figures

    with OutputSet(out_dir) as out:
        if isinstance(csv, tuple):  # rows (dicts): without pandas, as pandas would write them
            out.write_text(f"{command}.csv", csv_text(*csv))
        elif csv is not None:
            out.write_csv(f"{command}.csv", csv)
        if figure is not None:
            out.save_figure(text.file, figure)
        doc = sidecar(command, result.params, method=method, settings=settings,
                      status=result.status, wall_time_s=result.wall_time_s, results=result.results)
        out.write_json(f"{command}.json", add_figures(doc, *filter(None, [text])))
    return out.written
