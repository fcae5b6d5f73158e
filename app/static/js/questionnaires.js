// Questionnaire pages: a "Clear" button per answered group, because a chosen radio button
// cannot be unchosen by itself and every item may be left blank. Without this script the
// forms work the same, only without taking an answer back.
(function () {
  "use strict";

  function addClearButton(group) {
    var radios = group.querySelectorAll('input[type="radio"]');
    var button = document.createElement("button");
    button.type = "button";
    button.className = "button q-clear";
    button.textContent = "Clear";
    button.setAttribute("aria-label", "Clear the answer: " + group.getAttribute("data-clearable"));

    function update() {
      button.hidden = !group.querySelector('input[type="radio"]:checked');
    }

    button.addEventListener("click", function () {
      radios.forEach(function (radio) { radio.checked = false; });
      update();
      // Focus back into the group, not onto the now hidden button.
      if (radios.length) { radios[0].focus(); }
    });
    group.addEventListener("change", update);
    group.appendChild(button);
    update();
  }

  document.querySelectorAll("fieldset[data-clearable]").forEach(addClearButton);
})();
