"""``heliovision regs``: the sensor's register map, as a table, a C header or Markdown."""

NAME = "regs"
HELP = "print the sensor's register map (--c-header for processor firmware, --markdown for docs)"


def add_arguments(parser):
    form = parser.add_mutually_exclusive_group()
    form.add_argument("--c-header", action="store_true", help="a C header (#define per register and field)")
    form.add_argument("--markdown", action="store_true", help="the Markdown table of docs/sensor.md")


def run(args):
    from heliovision.hdl import regs

    result = {"id": regs.SENSOR_ID, "version": regs.VERSION, "match_words": regs.MATCH_WORDS,
              "registers": [{"name": r.name, "offset": r.offset, "kind": r.kind, "reset": r.init, "doc": r.doc,
                             "fields": [{"name": f.name, "lsb": f.lsb, "width": f.width, "doc": f.doc}
                                        for f in r.fields]} for r in regs.REGISTERS]}
    if args.c_header:
        result["text"] = regs.c_header()
    elif args.markdown:
        result["text"] = regs.markdown()
    return result


def text(result):
    if "text" in result:
        return result["text"].rstrip("\n")
    return "\n".join(f"0x{r['offset']:03X}  {r['name']:22s} {r['kind']:4s} {r['doc']}" for r in result["registers"])
