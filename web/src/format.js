// The one way a value reaches the page's text: `fmt` turns it into a string and `el` puts
// strings into elements as text nodes, so that no value is ever parsed as markup (the page sets
// no innerHTML). Its Content-Security-Policy would refuse an injected script or handler anyway.

/** A value as the page shows it: a number with `digits` decimals, "-" for none. */
export function fmt(v, digits = 3) {
  if (v === null || v === undefined) return "-";
  if (typeof v === "number") return Number.isFinite(v) ? v.toFixed(digits) : String(v);
  return String(v);
}

/**
 * A new element `tag` with `props` (properties set on it: `className`, `type`, `checked`,
 * `style` an object of CSS properties, `data` an object of data- attributes) and `children`
 * (elements, or anything else as its text).
 */
export function el(tag, props = {}, ...children) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(props)) {
    if (key === "style") Object.assign(node.style, value);
    else if (key === "data") Object.assign(node.dataset, value);
    else node[key] = value;
  }
  for (const child of children.flat()) {
    node.append(child instanceof Node ? child : document.createTextNode(String(child)));
  }
  return node;
}
