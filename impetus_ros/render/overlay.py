"""Lines of text over a movie frame (the colliders' wrenches on `impetus-bag render`): white on a
dark translucent box in the top-left corner, in Pillow's own font, sized to the frame."""
from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw, ImageFont

MARGIN = 8  # pixels from the frame's edge to the box, and from the box's edge to the text


def text_panel(frame: np.ndarray, lines: list[str]) -> np.ndarray:
    """``frame`` (H, W, 3) uint8 with ``lines`` written on it; the frame itself when there are none."""
    if not lines:
        return frame
    height = frame.shape[0]
    font = ImageFont.load_default(size=max(10, round(height / 40)))
    image = Image.fromarray(frame)
    draw = ImageDraw.Draw(image, "RGBA")
    text = "\n".join(lines)
    left, top, right, bottom = draw.multiline_textbbox((2 * MARGIN, 2 * MARGIN), text, font=font)
    draw.rectangle((MARGIN, MARGIN, right + MARGIN, bottom + MARGIN), fill=(0, 0, 0, 150))
    draw.multiline_text((2 * MARGIN, 2 * MARGIN), text, font=font, fill=(255, 255, 255, 255))
    return np.asarray(image)
