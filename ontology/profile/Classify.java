// Classification timing with the OWL API (the SOMA ratio of `sec ontology check`, bench/bench_soma.py).
// Usage: java -cp 'lib/*:.' Classify REASONER CATALOG [--without AXIOMTYPE]... FILE...
//   REASONER: hermit | elk. CATALOG: a catalog-v001.xml (Protege/ROBOT) resolving the imports offline,
//   or "-" for none. The FILEs' import closures are merged into one ontology, which is classified.
//   --without drops the axioms that mention a term of the sec namespace and are of that OWL API AxiomType
//   (e.g. DisjointClasses), or ABox (assertions), OneOf (holding ObjectOneOf), HasValue (ObjectHasValue), Nominals (both):
//   for finding which axiom pattern costs time.
// Prints "LOADED\t<axioms>\t<logical axioms>" and
// "CLASSIFIED\t<seconds>\t<consistent>\t<unsatisfiable>\t<cpu seconds>": wall and JVM CPU seconds of creating the
// reasoner and precomputeInferences(CLASS_HIERARCHY), loading excluded (CPU time is what a loaded shared
// machine does not inflate). Exit 2 when a file does not load.
import java.io.File;
import java.util.ArrayList;
import java.util.List;
import javax.xml.parsers.DocumentBuilderFactory;
import org.semanticweb.owlapi.apibinding.OWLManager;
import org.semanticweb.owlapi.model.*;
import org.semanticweb.owlapi.model.parameters.Imports;
import org.semanticweb.owlapi.reasoner.InferenceType;
import org.semanticweb.owlapi.reasoner.OWLReasoner;
import org.semanticweb.owlapi.reasoner.OWLReasonerFactory;
import org.semanticweb.owlapi.util.SimpleIRIMapper;
import org.w3c.dom.Element;
import org.w3c.dom.NodeList;

public class Classify {
    static final String SEC = "https://w3id.org/sec/ontology#";

    /** The <uri name=... uri=...> entries of an OASIS XML catalog as IRI mappers (relative to the catalog). */
    static void addCatalog(OWLOntologyManager m, File catalog) throws Exception {
        DocumentBuilderFactory f = DocumentBuilderFactory.newInstance();
        f.setNamespaceAware(true);
        f.setFeature("http://apache.org/xml/features/disallow-doctype-decl", true);
        NodeList uris = f.newDocumentBuilder().parse(catalog).getElementsByTagNameNS("*", "uri");
        for (int i = 0; i < uris.getLength(); i++) {
            Element e = (Element) uris.item(i);
            File target = new File(catalog.getAbsoluteFile().getParentFile().toURI().resolve(e.getAttribute("uri")));
            if (target.isFile()) {
                m.getIRIMappers().add(new SimpleIRIMapper(IRI.create(e.getAttribute("name")), IRI.create(target)));
            }
        }
    }

    public static void main(String[] args) throws Exception {
        String which = args[0];
        OWLOntologyManager m = OWLManager.createOWLOntologyManager();
        if (!args[1].equals("-")) {
            addCatalog(m, new File(args[1]));
        }
        List<String> without = new ArrayList<>();
        List<OWLOntology> loaded = new ArrayList<>();
        for (int i = 2; i < args.length; i++) {
            if (args[i].equals("--without")) {
                without.add(args[++i]);
                continue;
            }
            try {
                loaded.add(m.loadOntologyFromOntologyDocument(new File(args[i])));
            } catch (Exception e) {
                System.out.println("ERROR\t" + args[i] + "\t" + String.valueOf(e.getMessage()).replaceAll("\\s+", " "));
                System.exit(2);
            }
        }
        OWLOntology merged = m.createOntology(IRI.create("urn:sec:classify"));
        for (OWLOntology o : loaded) {
            o.importsClosure().forEach(c -> c.axioms().filter(a -> keep(a, without)).forEach(merged::addAxiom));
        }
        System.out.println("LOADED\t" + merged.getAxiomCount() + "\t" + merged.getLogicalAxiomCount());
        OWLReasonerFactory factory = which.equals("elk")
                ? new org.semanticweb.elk.owlapi.ElkReasonerFactory()
                : new org.semanticweb.HermiT.ReasonerFactory();
        com.sun.management.OperatingSystemMXBean os =
                (com.sun.management.OperatingSystemMXBean) java.lang.management.ManagementFactory.getOperatingSystemMXBean();
        long cpu0 = os.getProcessCpuTime();
        long start = System.nanoTime();
        OWLReasoner r = factory.createReasoner(merged);
        boolean consistent = r.isConsistent();
        if (consistent) {
            r.precomputeInferences(InferenceType.CLASS_HIERARCHY);
        }
        double seconds = (System.nanoTime() - start) / 1e9;
        double cpu = (os.getProcessCpuTime() - cpu0) / 1e9;
        long unsat = consistent ? r.getUnsatisfiableClasses().entities().filter(c -> !c.isOWLNothing()).count() : -1;
        System.out.println("CLASSIFIED\t" + seconds + "\t" + consistent + "\t" + unsat + "\t" + cpu);
        r.dispose();
        System.exit(0);
    }

    /** False for an axiom mentioning a sec term that --without names: by AxiomType, or OneOf, HasValue, Nominals
     *  (ObjectOneOf, ObjectHasValue, either inside), ABox (assertions). */
    static boolean keep(OWLAxiom a, List<String> without) {
        if (without.isEmpty() || a.signature().noneMatch(e -> e.getIRI().toString().startsWith(SEC))) {
            return true;
        }
        if (without.contains(a.getAxiomType().getName())) {
            return false;
        }
        if (without.contains("ABox") && AxiomType.ABoxAxiomTypes.contains(a.getAxiomType())) {
            return false;
        }
        if (without.contains("OneOf") && a.nestedClassExpressions().anyMatch(c -> c instanceof OWLObjectOneOf)) {
            return false;
        }
        if (without.contains("HasValue") && a.nestedClassExpressions().anyMatch(c -> c instanceof OWLObjectHasValue)) {
            return false;
        }
        return !(without.contains("Nominals") && a.nestedClassExpressions().anyMatch(
                c -> c instanceof OWLObjectHasValue || c instanceof OWLObjectOneOf));
    }
}
