// Builds the local copy of SOMA shipped in ontology/imports/ from a checkout of
// https://github.com/ease-crc/soma (owl/ folder), as SOMA's own deployment does
// (scripts/java, Collapser): every axiom of SOMA-ALL's import closure except DUL's,
// in one ontology with SOMA's published IRI http://www.ease-crc.org/ont/SOMA.owl that
// imports DUL; DUL is copied as it is. Both are written as RDF/XML (the sources are
// OWL functional syntax, which owlready2 cannot read); no axiom is changed.
// Usage: java -cp "$HOME/.cache/sec/owlapi-5.5.1/lib/*:." CollapseSoma SOMA_OWL_DIR OUT_DIR VERSION_NOTE
import java.io.File;
import java.util.Set;
import java.util.stream.Collectors;
import org.semanticweb.owlapi.apibinding.OWLManager;
import org.semanticweb.owlapi.formats.RDFXMLDocumentFormat;
import org.semanticweb.owlapi.model.*;
import org.semanticweb.owlapi.model.parameters.Imports;
import org.semanticweb.owlapi.util.AutoIRIMapper;
import org.semanticweb.owlapi.util.SimpleIRIMapper;

public class CollapseSoma {
    static final String BASE = "http://www.ease-crc.org/ont/";

    public static void main(String[] args) throws Exception {
        File src = new File(args[0]);
        File out = new File(args[1]);
        String note = args[2];
        OWLOntologyManager m = OWLManager.createOWLOntologyManager();
        for (File f : src.listFiles((d, n) -> n.endsWith(".owl"))) {
            m.getIRIMappers().add(new SimpleIRIMapper(IRI.create(BASE + f.getName()), IRI.create(f)));
        }
        OWLOntology all = m.loadOntologyFromOntologyDocument(new File(src, "SOMA-ALL.owl"));
        OWLOntology dul = m.getOntology(IRI.create(BASE + "DUL.owl"));
        OWLDataFactory df = m.getOWLDataFactory();
        OWLOntologyManager outM = OWLManager.createOWLOntologyManager();
        OWLOntology soma = outM.createOntology(IRI.create(BASE + "SOMA.owl"));
        Set<OWLAxiom> dulAxioms = dul.axioms().collect(Collectors.toSet());
        all.importsClosure().filter(o -> o != dul).forEach(o -> o.axioms()
                .filter(a -> !dulAxioms.contains(a)).forEach(soma::addAxiom));
        outM.applyChange(new AddImport(soma, df.getOWLImportsDeclaration(IRI.create(BASE + "DUL.owl"))));
        outM.applyChange(new AddOntologyAnnotation(soma, df.getOWLAnnotation(df.getOWLVersionInfo(),
                df.getOWLLiteral(note))));
        outM.applyChange(new AddOntologyAnnotation(soma, df.getOWLAnnotation(df.getRDFSComment(), df.getOWLLiteral(
                "SOMA collapsed: every axiom of SOMA-ALL and its imports except DUL, as SOMA publishes it at "
                + BASE + "SOMA.owl; converted to RDF/XML by ontology/imports/soma/CollapseSoma.java of the sec toolkit."))));
        out.mkdirs();
        outM.saveOntology(soma, new RDFXMLDocumentFormat(), IRI.create(new File(out, "SOMA.owl")));
        m.saveOntology(dul, new RDFXMLDocumentFormat(), IRI.create(new File(out, "DUL.owl")));
        System.out.println("SOMA axioms " + soma.getAxiomCount() + ", DUL axioms " + dul.getAxiomCount());
    }
}
