// SPDX-License-Identifier: GPL-3.0-or-later
//
// Flamenco job type: Analytic Raycast's `validate` over many .blend files, a chunk of
// files a task (or, with `frames`, a chunk of one file's frames a task, as Blender's own
// render job type chunks them), then one `merge` of their reports into the job's summary.
//
// Install: copy this file into the `scripts/` folder beside flamenco-manager and restart
// the Manager; the job type is then "analytic-raycast-validate". Workers need the
// extension installed in their Blender (or any `command` that runs `python -m addon`).
//
// Every task passes the same --root (the folder the job's files share, or the `root`
// setting), so reports are named as a single run names them (REPORT_DIR/a/scene.json)
// and never collide; each writes its own summary (summary-validate-001.json ...), which
// the final merge skips. Tasks pass --exit-zero: a file that disagrees or cannot be read
// is a verdict in its report, not a failed task (the Manager fails a job once 10% of
// its tasks fail); a task still fails when its reports cannot be written.
//
// Paths are taken in normal form (/s/./a.blend and /s//a.blend are /s/a.blend, .. resolved
// as text), so one file cannot be listed twice under two spellings, and a file outside
// root (/s/../etc/x.blend under /s) is refused at submission.

const JOB_TYPE = {
    label: "Analytic Raycast Validate",
    description: "Check .blend files against Blender's ray_cast: a report per file, one summary",
    settings: [
        { key: "files", type: "string", required: true,
          description: "The .blend files, one path a line (absolute, or relative to root)" },
        { key: "report_dir", type: "string", subtype: "dir_path", required: true,
          description: "Folder for the reports and the job's summary.json (best a fresh one)" },
        { key: "frames", type: "string", default: "",
          description: "Frames to check, as the render job type takes them (47, 1-30, '3, 5-10'; every n-th: 1-100:10); empty: each file's own frame" },
        { key: "chunk_size", type: "int32", default: 20, propargs: { min: 1 },
          description: "Files a task, or with frames, frames of one file a task (one Blender start each)" },
        { key: "command", type: "string", default: "blender -b -c analytic_raycast",
          description: "What runs the add-on's command line, e.g. {blender} -b -c analytic_raycast" },
        { key: "extra_args", type: "string", default: "",
          description: "More validate options, e.g. --stride 4 --images DIR" },
        { key: "root", type: "string", subtype: "dir_path", default: "",
          description: "Reports are named by the files' paths under it (default: the folder they share)" },
    ],
};

function compileJob(job) {
    const settings = withDefaults(job.settings);
    const command = shellSplit(String(settings.command));
    if (command.length == 0) {
        throw "command is empty: it should run the add-on, e.g. blender -b -c analytic_raycast";
    }
    const extra = shellSplit(String(settings.extra_args || ""));
    const reportText = String(settings.report_dir || "").trim();
    if (!isAbsolute(reportText)) {
        throw `report_dir must be an absolute path (workers run elsewhere), not "${reportText}"`;
    }
    const reportDir = folder(reportText, "report_dir").replace(/\/$/, "");
    if (!reportDir) throw `report_dir must be a folder below the top, not "${reportText}"`;
    const rootText = String(settings.root || "").trim();
    if (rootText && !isAbsolute(rootText)) throw `root must be an absolute path, not ${rootText}`;
    const given = rootText && folder(rootText, "root");
    const files = listFiles(String(settings.files || ""), given);
    const root = given || sharedFolder(files);
    const chunkSize = Number(settings.chunk_size);
    if (!Number.isInteger(chunkSize) || chunkSize < 1) {
        throw `chunk_size must be a whole number of files, at least 1, not ${settings.chunk_size}`;
    }

    // A chunk is [files, frames text or null]: files a task, or one file's frames a task.
    const chunks = [];
    const frames = frameList(String(settings.frames || "").trim());
    if (frames === null) {
        for (let start = 0; start < files.length; start += chunkSize) {
            chunks.push([files.slice(start, start + chunkSize), null]);
        }
    } else {
        for (const file of files) {
            for (let start = 0; start < frames.length; start += chunkSize) {
                chunks.push([[file], rangesText(frames.slice(start, start + chunkSize))]);
            }
        }
    }
    const width = Math.max(3, String(chunks.length).length);
    const names = chunks.map((_, i) => `validate-${zeroPadded(i + 1, width)}`);
    refuseCollisions(files, root, names);

    const merge = author.Task("merge", "blender");
    merge.addCommand(author.Command("exec", {
        exe: command[0],
        args: command.slice(1).concat([
            "merge", `${reportDir}/`, "--out", `${reportDir}/summary.json`, "--exit-zero",
        ]),
    }));
    chunks.forEach(([chunk, range], i) => {
        const task = author.Task(names[i], "blender");
        task.addCommand(author.Command("exec", {
            exe: command[0],
            args: command.slice(1).concat(["validate"], chunk, range ? ["--frames", range] : [], [
                "--root", root, "--report", `${reportDir}/`,
                "--summary", `summary-${names[i]}.json`, "--exit-zero",
            ], extra),
        }));
        job.addTask(task);
        merge.addDependency(task);
    });
    job.addTask(merge); // after its dependencies: the Manager stores the task as added
    const what = frames === null ? "" : `, ${frames.length} frames each`;
    print(`${files.length} files${what} in ${chunks.length} tasks under ${root}, reports in ${reportDir}`);
}

// The frames of a range text (47, 1-30, "3, 5-10", 1-100:10) in order, none twice; null
// for an empty text (each file's own frame). As validate reads them: refused alike.
function frameList(text) {
    if (!text) return null;
    const seen = Object.create(null);
    const out = [];
    for (const item of text.split(",").map((part) => part.trim())) {
        const m = /^(-?\d+)(?:\s*-\s*(-?\d+))?(?:\s*:\s*(\d+))?$/.exec(item);
        if (!m) throw `frames: "${item}" is not a frame, a range A-B or A-B:STEP`;
        const first = Number(m[1]), last = m[2] === undefined ? first : Number(m[2]);
        const step = m[3] === undefined ? 1 : Number(m[3]);
        if (last < first || step < 1) throw `frames: "${item}" runs backwards or by a step below 1`;
        if (Math.abs(first) > 1048574 || Math.abs(last) > 1048574) {
            throw `frames: Blender's frames are within +-1048574, not "${item}"`;
        }
        if (out.length + (last - first) / step > 100000) throw "frames: more than 100,000 frames";
        for (let f = first; f <= last; f += step) {
            if (!seen[f]) {
                seen[f] = true;
                out.push(f);
            }
        }
    }
    return out.sort((a, b) => a - b);
}

// Frames (sorted) as the shortest range text: 1-10, 12, 14-16.
function rangesText(frames) {
    const parts = [];
    let start = frames[0], end = frames[0];
    for (const f of frames.slice(1).concat([null])) {
        if (f !== null && f === end + 1) {
            end = f;
            continue;
        }
        parts.push(start === end ? String(start) : `${start}-${end}`);
        start = end = f;
    }
    return parts.join(",");
}

// The job's settings, with JOB_TYPE's defaults for those not given (a job submitted
// through the API need not carry them).
function withDefaults(given) {
    const settings = {};
    for (const setting of JOB_TYPE.settings) {
        if ("default" in setting) settings[setting.key] = setting.default;
    }
    for (const key in given || {}) {
        if (given[key] !== undefined && given[key] !== null) settings[key] = given[key];
    }
    return settings;
}

// The files, one a line: blank lines skipped, each absolute (or a Manager variable such
// as {render}/a.blend, or relative to root when one is given), in normal form (so that
// /s/a.blend and /s/./a.blend are one file), under root when one is given, none twice
// and no two sharing their outputs (as validate names them: the path less its suffix).
function listFiles(text, root) {
    const files = [];
    const seen = Object.create(null);
    for (const line of text.split(/\r?\n/)) {
        const given = line.trim();
        if (!given) continue;
        if (!isAbsolute(given) && !root) {
            throw `${given}: give absolute paths, or a root for relative ones (workers run elsewhere)`;
        }
        const file = normalised(isAbsolute(given) ? given : `${root.replace(/\/$/, "")}/${given}`);
        const named = file == given ? given : `${given} (that is ${file})`;
        if (root && !isUnder(file, root)) {
            throw `${named} is not under root ${root}: list only files inside it`;
        }
        if (!root && climbs(file)) throw `${named}: .. climbs out of ${file.split("/")[0]}`;
        // Linux reads //s/a.blend as /s/a.blend: taken for the same file, not a UNC share's
        const same = file.replace(/^\/\//, "/");
        const outputs = withoutSuffix(same);
        const before = seen[outputs];
        if (before && before.same == same) throw `${named} is listed twice (as ${before.given})`;
        if (before) {
            throw `${named} and ${before.given} would write the same reports (validate names ` +
                "them by the file's path less its suffix)";
        }
        seen[outputs] = { same, given };
        files.push(file);
    }
    if (files.length == 0) throw "files lists no .blend file: one path a line";
    return files;
}

// A path in normal form, as Go's path.Clean lexically: forward slashes, no empty or "."
// parts, ".." resolved against the part before it. Its start is kept: a drive letter
// (C:/), a UNC share's // or a Manager variable ({render}); ".." at / or C:/ stays there,
// as the system's does, and one above a variable is kept (climbs() finds it).
function normalised(file) {
    const text = String(file).replace(/\\/g, "/");
    const start = /^([A-Za-z]:\/|\/\/(?=[^/])|\/|\{[^}]+\}(?=\/|$))/.exec(text);
    const head = start ? start[0] : "";
    const rooted = head.endsWith("/");
    const parts = [];
    for (const part of text.slice(head.length).split("/")) {
        if (part == "" || part == ".") continue;
        if (part == ".." && parts.length && parts[parts.length - 1] != "..") parts.pop();
        else if (part != ".." || !rooted) parts.push(part);
    }
    if (rooted) return head + parts.join("/");
    if (head) return [head].concat(parts).join("/");
    return parts.join("/") || ".";
}

// Whether a path in normal form climbs out of its start ({render}/../x.blend).
function climbs(file) {
    return file.split("/").indexOf("..") >= 0;
}

// A folder setting (report_dir, root) in normal form; refused if it climbs out of its start.
function folder(text, setting) {
    const normal = normalised(text);
    if (climbs(normal)) throw `${setting} ${text}: .. climbs out of ${normal.split("/")[0]}`;
    return normal;
}

// The path less its suffix, as validate names a file's outputs (Python's Path.suffix:
// a last dot that is neither the name's first nor its last character).
function withoutSuffix(file) {
    const slash = file.lastIndexOf("/");
    const dot = file.lastIndexOf(".");
    return dot > slash + 1 && dot < file.length - 1 ? file.slice(0, dot) : file;
}

function isUnder(file, root) {
    const folder = root.replace(/\/$/, "");
    return file.slice(0, folder.length + 1) == `${folder}/`;
}

function zeroPadded(number, width) {
    let text = String(number);
    while (text.length < width) text = `0${text}`;
    return text;
}

function isAbsolute(file) {
    return /^([A-Za-z]:)?[\\/]/.test(file) || /^\{[^}]+\}/.test(file);
}

// The deepest folder holding every file, as the command line's default --root is.
function sharedFolder(files) {
    let common = path.dirname(files[0]).split("/");
    for (const file of files.slice(1)) {
        const parts = path.dirname(file).split("/");
        let n = 0;
        while (n < common.length && n < parts.length && common[n] == parts[n]) n++;
        common = common.slice(0, n);
    }
    if (common.length == 0) {
        throw "the files share no folder (on a Manager with two-way variables, set root and " +
            "list the files relative to it)";
    }
    const root = common.join("/");
    return root == "" || /^[A-Za-z]:$/.test(root) ? `${root}/` : root;
}

// A file directly in root whose report would be a summary of this job is refused: merge
// would skip it, or the summary would overwrite it.
function refuseCollisions(files, root, names) {
    const summaries = ["summary"].concat(names.map((name) => `summary-${name}`));
    for (const file of files) {
        if (path.dirname(file) != root.replace(/\/$/, "") && path.dirname(file) != root) continue;
        if (summaries.indexOf(path.stem(file)) >= 0) {
            throw `${file}: its report would be the summary ${path.stem(file)}.json; rename it`;
        }
    }
}
