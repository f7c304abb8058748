"""Widgets drawn as static HTML from the widget state a kernel sent while it ran (no JavaScript needed).

Text, HTML, choices (as a lettered list), values, images and output areas are drawn; buttons, which do
nothing on a static page, and hidden widgets are left out.
"""

from __future__ import annotations

import html

_BOXES = {"VBoxModel", "HBoxModel", "BoxModel", "GridBoxModel", "AccordionModel", "TabModel", "StackModel"}
_CHOICES = {
    "RadioButtonsModel",
    "ToggleButtonsModel",
    "DropdownModel",
    "SelectModel",
    "SelectMultipleModel",
    "SelectionSliderModel",
}
_VALUES = {
    "FloatSliderModel",
    "IntSliderModel",
    "FloatLogSliderModel",
    "FloatRangeSliderModel",
    "IntRangeSliderModel",
    "BoundedFloatTextModel",
    "BoundedIntTextModel",
    "FloatTextModel",
    "IntTextModel",
    "TextModel",
    "TextareaModel",
    "ProgressModel",
    "FloatProgressModel",
    "IntProgressModel",
}


def widget_html(model_id: str, state: dict, buffers: dict, depth: int = 0) -> str:
    """Render a widget tree as static HTML, from the widget state the kernel sent while executing.

    Text, HTML, choices (as a lettered list), values, images and output areas are drawn; buttons, which
    do nothing on a static page, and hidden widgets are left out.
    """
    model = state.get(model_id)
    if model is None or depth > 50:
        return ""
    layout = state.get(_model_ref(model.get("layout")), {})
    if layout.get("display") == "none" or layout.get("visibility") == "hidden":
        return ""
    name = model.get("_model_name", "")
    description = html.escape(str(model.get("description") or ""))
    if name in _BOXES:
        children = [widget_html(_model_ref(c), state, buffers, depth + 1) for c in model.get("children", [])]
        flow = "display:flex;flex-wrap:wrap;gap:0.6em;align-items:center" if name == "HBoxModel" else ""
        return f"<div style='{flow}'>{''.join(children)}</div>"
    if name in {"HTMLModel", "HTMLMathModel"}:
        return f"<div>{description} {model.get('value', '')}</div>" if model.get("value") else ""
    if name == "LabelModel":
        return f"<div>{html.escape(str(model.get('value', '')))}</div>" if model.get("value") else ""
    if name in _CHOICES:
        items = "".join(
            f"<li>{html.escape(_unlettered(i, str(label)))}</li>"
            for i, label in enumerate(model.get("_options_labels", []))
        )
        return f"<div>{description}<ol type='A'>{items}</ol></div>"
    if name in {"CheckboxModel", "ToggleButtonModel"}:
        return f"<div>{'☑' if model.get('value') else '☐'} {description}</div>"
    if name in _VALUES:
        return f"<div>{description} <b>{html.escape(str(model.get('value', '')))}</b></div>"
    if name == "ImageModel":
        data = buffers.get(model_id, {}).get(("value",), {}).get("data")
        image_format = html.escape(str(model.get("format", "png")))
        return f"<img src='data:image/{image_format};base64,{data}'/>" if data else ""
    if name == "OutputModel":
        return "".join(_output_html(output) for output in model.get("outputs", []))
    return ""


def _unlettered(index: int, label: str) -> str:
    """``"B. text"`` -> ``"text"`` for the second choice: the lettered list puts the letter back."""
    prefix = f"{chr(ord('A') + index)}. "
    return label[len(prefix) :] if index < 26 and label.startswith(prefix) else label


def _model_ref(reference) -> str:
    return reference[len("IPY_MODEL_") :] if isinstance(reference, str) else ""


def _output_html(output: dict) -> str:
    if output.get("output_type") == "stream":
        return f"<pre>{html.escape(output.get('text', ''))}</pre>"
    data = output.get("data", {})
    if "text/html" in data:
        value = data["text/html"]
        return "".join(value) if isinstance(value, list) else value
    if "image/png" in data:
        return f"<img src='data:image/png;base64,{data['image/png']}'/>"
    if "text/plain" in data:
        return f"<pre>{html.escape(str(data['text/plain']))}</pre>"
    return ""
