"""Getting the networks on a machine without ../shared (issue 18): a card whose weights are nowhere says where it
looked and the command that gets them; `cnnslam models fetch --from DIR` copies them into the cache (checked
against the card's size and SHA-256), after which the card loads; a wrong file is refused, both when fetched and
when found. The card is a copy of the project's PyDNet card in a temporary folder (so the project's own
../shared is not beside it), run with a cache and a current folder of the test's own.

  /usr/bin/python3 tests/app/test_models.py BUILD_DIR SOURCE_DIR SHARED_DIR
Exit 0 on success, 77 (skipped) without the weights in SHARED_DIR, 1 on a failure.
"""
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "support"))
from script_checks import check, finish, skip  # noqa: E402

BUILD, SOURCE, SHARED = sys.argv[1], sys.argv[2], sys.argv[3]
CLI = os.path.abspath(os.path.join(BUILD, "app", "cnnslam"))
WEIGHTS = os.path.join(SHARED, "models", "pydnet-matterport", "pydnet_matterport_640x448.onnx")
if not os.path.isfile(WEIGHTS):
    skip(f"{WEIGHTS} not found")

with tempfile.TemporaryDirectory(prefix="cnnslam_models_") as tmp:
    cards = os.path.join(tmp, "a", "b", "cards")
    os.makedirs(cards)
    card = os.path.join(cards, "pydnet.yaml")
    text = open(os.path.join(SOURCE, "models", "pydnet-matterport-320x256.yaml")).read()
    open(card, "w").write(text)
    env = {k: v for k, v in os.environ.items() if k not in ("CNNSLAM_SHARED_DIR", "CNNSLAM_MODELS")}
    env["CNNSLAM_CACHE"] = os.path.join(tmp, "cache")

    def cli(*args):
        r = subprocess.run([CLI, *args], cwd=tmp, env=env, capture_output=True, text=True)
        return r.returncode, r.stdout + r.stderr

    code, out = cli("models", card)
    check(code == 1 and "NOT FOUND" in out and "cnnslam models fetch --from" in out,
          f"models: a card without weights says so and how to get them (exit {code})")
    image = os.path.join(SHARED, "data", "7scenes-redkitchen-a", "frame-000000.color.png")
    code, out = cli("predict", "--model", card, image, "--out", os.path.join(tmp, "p"))
    lines = [line for line in out.splitlines() if line.strip()]
    check(code == 1 and len(lines) == 1 and card in out and "looked in" in out and "models fetch" in out,
          f"a command that needs the weights names the card, where it looked and the fetch command: {lines[:2]}")

    # A wrong file in the source is refused, and nothing lands in the cache.
    wrong = os.path.join(tmp, "wrong", "pydnet-matterport")
    os.makedirs(wrong)
    open(os.path.join(wrong, "pydnet_matterport_640x448.onnx"), "wb").write(b"not a network" * 100)
    code, out = cli("models", "fetch", "--from", os.path.join(tmp, "wrong"), card)
    check(code == 1 and "not the card's" in out, f"fetch refuses a file of another size or checksum (exit {code})")
    check(not os.path.exists(os.path.join(tmp, "cache", "pydnet-matterport", "pydnet_matterport_640x448.onnx")),
          "nothing wrong lands in the cache")

    code, out = cli("models", "fetch", "--from", os.path.join(SHARED, "models"), card)
    cached = os.path.join(tmp, "cache", "pydnet-matterport", "pydnet_matterport_640x448.onnx")
    check(code == 0 and "checksum ok" in out and os.path.isfile(cached), f"fetch --from DIR fills the cache: {out.strip()}")
    code, out = cli("models", card)
    check(code == 0 and cached in out and "checksum ok" in out, "models: the card now finds its weights in the cache")
    code, out = cli("models", "fetch", "--from", os.path.join(tmp, "wrong"), card)
    check(code == 0 and "already there" in out, "fetch again: already there")

    # A card whose checksum is not that of the file it finds is refused when loaded.
    bad = os.path.join(cards, "bad.yaml")
    open(bad, "w").write(text.replace("sha256: b3f1", "sha256: 0000"))
    code, out = cli("predict", "--model", bad, image, "--out", os.path.join(tmp, "p"))
    check(code == 1 and "SHA-256" in out and bad in out, f"a file that is not the card's is refused at load: {out.strip()[:200]}")

    # Weights that are not a network: one line naming the card and the file, without OpenCV's own noise.
    junk_card = os.path.join(cards, "junk.yaml")
    open(os.path.join(cards, "junk.onnx"), "wb").write(b"garbage, not ONNX")
    junk = "\n".join(line for line in text.splitlines() if not line.startswith(("sha256:", "size_bytes:")))
    open(junk_card, "w").write(junk.replace("weights: pydnet_matterport_640x448.onnx", "weights: junk.onnx") + "\n")
    code, out = cli("predict", "--model", junk_card, image, "--out", os.path.join(tmp, "p"))
    lines = [line for line in out.splitlines() if line.strip()]
    check(code == 1 and len(lines) == 1 and junk_card in out and "cannot load weights" in out
          and "onnx_importer.cpp" not in out, f"weights that are not a network: one clean line: {lines[:3]}")

finish()
