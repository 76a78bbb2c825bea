// Sign-in: an API key (from `gearwatch apikey create --role ROLE`), kept in sessionStorage only.
"use strict";

document.addEventListener("DOMContentLoaded", () => {
  const { h } = GW;
  const main = GW.frame("Sign in");
  const status = h("div", { "aria-live": "polite" });
  const key = h("input", { type: "password", name: "key", autocomplete: "off", required: true, id: "api-key",
    placeholder: "API key" });
  const form = h("form", { class: "card", id: "signin" },
    h("p", {}, "Paste the API key an administrator gave you (",
      h("code", {}, "gearwatch apikey create --role read"), "). It stays in this browser tab only."),
    h("label", {}, "API key", key),
    h("div", { class: "actions" }, h("button", { class: "primary", type: "submit" }, "Sign in")), status);
  main.append(form);
  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    GW.setKey(key.value.trim());
    try {
      await GW.api("/assets", { redirect401: false });
      const next = GW.param("next");
      // only same-origin paths: never follow a next= to another site
      location.assign(next && next.startsWith("/") && !next.startsWith("//") ? next : "/");
    } catch (err) {
      GW.signOut();
      GW.clear(status).append(GW.note("error", err.status === 401 ? "That key is not valid." : err.message));
    }
  });
});
