(function () {
  "use strict";
  var block = document.getElementById("board-data");
  if (!block) { return; }
  var data = JSON.parse(block.textContent);
  function compare(a, b, sign) {
    if (a === null && b === null) { return 0; }
    if (a === null) { return 1; }
    if (b === null) { return -1; }
    if (typeof a === "string") { return sign * a.localeCompare(b); }
    return sign * (a - b);
  }
  Array.prototype.forEach.call(document.querySelectorAll("table.board[data-group]"), function (table) {
    var values = data.groups[table.getAttribute("data-group")];
    var body = table.querySelector("tbody.ranked");
    if (!values || !body) { return; }
    Array.prototype.forEach.call(table.querySelectorAll("th[data-key] button"), function (button) {
      button.addEventListener("click", function () {
        var th = button.parentNode;
        var key = th.getAttribute("data-key");
        var better = th.getAttribute("data-dir");
        var now = th.getAttribute("aria-sort");
        var order = now === "ascending" ? "descending" : now === "descending" ? "ascending"
          : (better === "higher" ? "descending" : "ascending");
        Array.prototype.forEach.call(table.querySelectorAll("th[data-key]"), function (h) {
          h.setAttribute("aria-sort", "none");
        });
        th.setAttribute("aria-sort", order);
        var sign = order === "ascending" ? 1 : -1;
        var rows = Array.prototype.slice.call(body.rows);
        rows.sort(function (x, y) {
          var vx = values[x.getAttribute("data-entry")] || {};
          var vy = values[y.getAttribute("data-entry")] || {};
          return compare(vx[key] === undefined ? null : vx[key], vy[key] === undefined ? null : vy[key], sign);
        });
        rows.forEach(function (r) { body.appendChild(r); });
      });
    });
  });
}());
