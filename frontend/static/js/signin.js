// Sign-in: an API key an administrator made, kept for this browser session only: in the tab's
// sessionStorage (handed to new tabs of the dashboard over a same-origin BroadcastChannel,
// common.js), never in localStorage or a cookie.
"use strict";

document.addEventListener("DOMContentLoaded", () => {
  const { h } = GW;
  const need = ["read", "ingest", "admin"].includes(GW.param("role")) ? GW.param("role") : "read";
  const main = GW.frame("Sign in", { role: need });
  const status = h("div", { "aria-live": "polite" });
  const key = h("input", { type: "password", name: "key", autocomplete: "off", required: true, id: "api-key",
    placeholder: "API key" });
  const form = h("form", { class: "card", id: "signin" },
    h("p", { id: "role-hint" }, "This page needs a key with role ", h("strong", {}, GW.ROLE_WORDS[need]),
      need === "admin" ? "." : " or higher.",
      " Ask an administrator for one; they make it with ",
      h("code", {}, `gearwatch apikey create --role ${need}`), "."),
    h("p", { class: "muted small" }, "The key stays in this browser session only: open tabs of the dashboard share it, ",
      "and it is forgotten when you sign out or close the browser's tabs."),
    h("label", {}, "API key", key),
    h("div", { class: "actions" }, h("button", { class: "primary", type: "submit" }, "Sign in")), status);
  main.append(form);
  const next = GW.param("next");
  const target = next && next.startsWith("/") && !next.startsWith("//") ? next : "/fleet.html";
  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    GW.setKey(key.value.trim());
    try {
      const w = await GW.api("/whoami", { redirect401: false });
      const rank = { read: 0, ingest: 1, admin: 2 };
      if (rank[w.role] < rank[need]) {
        GW.forgetKey();
        GW.clear(status).append(GW.note("error", `That key has role ${w.role}; this page needs ${need}. `,
          "Sign in with a key that has that role."));
        return;
      }
      // only same-origin paths: never follow a next= to another site
      location.assign(target);
    } catch (err) {
      GW.forgetKey();
      GW.clear(status).append(GW.note("error", err.status === 401 ? "That key is not valid: check it was pasted whole, or ask for a new one." : err.message));
    }
  });
});
