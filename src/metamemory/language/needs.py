"""Needs and the things that meet them: "somewhere to sit" -> bench, chair, sofa ...

A person asks for what they want to do, a memory holds captions of things. This table is common
knowledge about what everyday things are for (the paper's agent is told the same: for "where can
I deposit money?" search for "ATM" or "bank"). A need matches when every cue word of one of its
entries appears (as a lemma) in the question; the things are then searched alongside the need.
"""

from __future__ import annotations

from .words import content_words, tokens

#: (what the need is, as written; things that meet it)
PURPOSES: tuple[tuple[str, tuple[str, ...]], ...] = tuple(
    (cues, tuple(t.strip() for t in things.split(",")))
    for cues, things in (
        ("sit", "bench, chair, sofa, couch, seat, stool"),
        ("seat", "bench, chair, sofa, couch, seat"),
        ("rest", "bench, sofa, couch, chair"),
        ("tired", "bench, sofa, couch, chair"),
        ("relax", "sofa, couch, bench, lounge"),
        ("lie down", "sofa, couch, bench"),
        ("wait", "bench, chair, sofa"),
        ("drink", "water dispenser, water fountain, vending machine, cafe"),
        ("thirsty", "water dispenser, water fountain, vending machine"),
        ("water", "water dispenser, water fountain, drinking fountain"),
        ("refill bottle", "water dispenser, water fountain"),
        ("coffee", "coffee machine, cafe, vending machine"),
        ("snack", "vending machine, cafeteria, cafe"),
        ("hungry", "cafeteria, vending machine, restaurant, cafe"),
        ("eat", "cafeteria, restaurant, vending machine, table"),
        ("food", "cafeteria, restaurant, vending machine"),
        ("lunch", "cafeteria, restaurant, table"),
        ("heat", "microwave"),
        ("warm", "microwave"),
        ("warm food", "microwave"),
        ("keep cold", "refrigerator, fridge"),
        ("chill", "refrigerator, fridge"),
        ("fridge", "refrigerator"),
        ("throw", "trash bin, recycling bin, garbage can"),
        ("trash", "trash bin, garbage can"),
        ("rubbish", "trash bin, garbage can"),
        ("garbage", "trash bin, garbage can"),
        ("litter", "trash bin"),
        ("dispose", "trash bin, recycling bin"),
        ("recycle", "recycling bin, trash bin"),
        ("recyclable", "recycling bin, trash bin"),
        ("print", "printer"),
        ("copy", "printer, copier"),
        ("cash", "ATM, bank"),
        ("money", "ATM, bank"),
        ("withdraw", "ATM, bank"),
        ("deposit", "ATM, bank"),
        ("fire", "fire extinguisher, fire alarm"),
        ("extinguish", "fire extinguisher"),
        ("hurt", "first aid kit"),
        ("injured", "first aid kit"),
        ("injury", "first aid kit"),
        ("bandage", "first aid kit"),
        ("plaster", "first aid kit"),
        ("patch", "first aid kit"),
        ("bleed", "first aid kit"),
        ("cut finger", "first aid kit"),
        ("first aid", "first aid kit"),
        ("police", "emergency call box, emergency phone, police"),
        ("emergency", "emergency call box, emergency phone, first aid kit, fire extinguisher"),
        ("charge", "charging station, power outlet"),
        ("toilet", "restroom, toilet"),
        ("restroom", "restroom"),
        ("wash hand", "restroom, sink"),
        ("wash", "restroom, sink"),
        ("rinse", "restroom, sink"),
        ("pee", "restroom, toilet"),
        ("read", "library, bookshelf"),
        ("book", "bookshelf, library"),
        ("study", "library, desk, table"),
        ("work", "desk, table, office"),
        ("chess", "chess table"),
        ("exercise", "gym"),
        ("work out", "gym"),
        ("play ball", "ball, basketball court, soccer field"),
        ("hoop", "basketball court, basketball hoop"),
        ("basketball", "basketball court"),
        ("football", "soccer field, football field, ball"),
        ("soccer", "soccer field"),
        ("swim", "swimming pool"),
        ("bus", "bus stop"),
        ("locker", "locker"),
        ("store bag", "locker"),
        ("store belonging", "locker"),
        ("park car", "parking lot"),
        ("park bike", "bike rack"),
        ("park bicycle", "bike rack"),
        ("plant", "potted plant"),
        ("water plant", "potted plant, water dispenser"),
    )
)
#: (cue lemmas that must all appear, things that meet the need)
NEEDS: tuple[tuple[frozenset[str], tuple[str, ...]], ...] = tuple(
    (frozenset(cues.split()), things) for cues, things in PURPOSES
)


def purpose_texts() -> list[str]:
    """Each need of the table said as a sentence, with the things that meet it ("somewhere to
    withdraw: ATM, bank"), for matching a need the cue words miss by meaning (the agent's
    grounding does it with the memory's embedder: "pull some money out" is a withdrawal)."""
    return [f"somewhere to {cues}: {', '.join(things)}" for cues, things in PURPOSES]


def things_for(need: str) -> list[str]:
    """The things that meet ``need`` ("sit down for a bit" -> bench, chair, sofa, ...), without
    duplicates; [] when the table knows no such need. The need's own order decides: its first cue
    word leads ("throw away my coffee cup" is about throwing, not coffee), then the most specific
    entry (more cue words)."""
    words = content_words(need) + tokens(need)
    lemmas = set(words)
    hits = [
        (min(words.index(c) for c in cues), -len(cues), things) for cues, things in NEEDS if cues <= lemmas
    ]
    out: list[str] = []
    for _, _, things in sorted(hits, key=lambda h: (h[0], h[1])):
        out.extend(t for t in things if t not in out)
    return out
